<?xml version="1.0" encoding="UTF-8"?>
<!-- One zebra crossing over the pod's outgoing arm; priority: pedestrians have right of way in SUMO. -->
<connections>
    <crossing node="C" edges="CE" priority="true" width="2.0"/>
</connections>
