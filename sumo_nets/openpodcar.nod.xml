<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's experiment: the pod's straight path (west to east) and the pedestrians' path (south to
     north) meet orthogonally at one zebra crossing at node C. -->
<nodes>
    <node id="W" x="-20.0" y="0.0" type="priority"/>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="E" x="20.0" y="0.0" type="priority"/>
    <node id="S" x="0.0" y="-12.0" type="priority"/>
    <node id="N" x="0.0" y="12.0" type="priority"/>
</nodes>
