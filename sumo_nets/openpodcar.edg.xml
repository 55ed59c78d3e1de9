<?xml version="1.0" encoding="UTF-8"?>
<!-- The pod's road is one lane with the pod's firmware limit of 0.2 m/s; footpaths lead to the crossing. -->
<edges>
    <edge id="WC" from="W" to="C" numLanes="1" speed="0.2" width="2.0" disallow="pedestrian"/>
    <edge id="CE" from="C" to="E" numLanes="1" speed="0.2" width="2.0" disallow="pedestrian"/>
    <edge id="SC" from="S" to="C" numLanes="1" speed="1.4" width="2.0" allow="pedestrian"/>
    <edge id="CN" from="C" to="N" numLanes="1" speed="1.4" width="2.0" allow="pedestrian"/>
</edges>
