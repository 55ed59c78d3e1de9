<?xml version="1.0" encoding="UTF-8"?>
<!-- The zebra crossing over the street's east arm: pedestrians have priority (SUMO: priority="true"). -->
<connections>
    <crossing node="C" edges="CE EC" priority="true" width="4.0"/>
</connections>
