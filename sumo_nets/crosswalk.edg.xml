<?xml version="1.0" encoding="UTF-8"?>
<!-- One 3.2 m lane each way at 50 km/h (13.89 m/s). -->
<edges>
    <edge id="WC" from="W" to="C" numLanes="1" speed="13.89" disallow="pedestrian"/>
    <edge id="CW" from="C" to="W" numLanes="1" speed="13.89" disallow="pedestrian"/>
    <edge id="CE" from="C" to="E" numLanes="1" speed="13.89" disallow="pedestrian"/>
    <edge id="EC" from="E" to="C" numLanes="1" speed="13.89" disallow="pedestrian"/>
    <edge id="SC" from="S" to="C" numLanes="1" speed="1.4" width="3.0" allow="pedestrian"/>
    <edge id="CN" from="C" to="N" numLanes="1" speed="1.4" width="3.0" allow="pedestrian"/>
</edges>
