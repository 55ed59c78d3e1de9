<?xml version="1.0" encoding="UTF-8"?>
<!-- An urban two-way street (west-east) with a mid-block zebra crossing at node C; footpaths lead to it. -->
<nodes>
    <node id="W" x="-250.0" y="0.0" type="priority"/>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="E" x="250.0" y="0.0" type="priority"/>
    <node id="S" x="0.0" y="-30.0" type="priority"/>
    <node id="N" x="0.0" y="30.0" type="priority"/>
</nodes>
