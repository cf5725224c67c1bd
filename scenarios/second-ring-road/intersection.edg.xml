<?xml version="1.0" encoding="UTF-8"?>
<!-- Arterial legs W/E: 4 lanes at 16.67 m/s; cross-road legs N/S: 2 lanes at 13.89 m/s. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="W2C" from="W" to="C" numLanes="4" speed="16.67"/>
    <edge id="C2E" from="C" to="E" numLanes="4" speed="16.67"/>
    <edge id="E2C" from="E" to="C" numLanes="4" speed="16.67"/>
    <edge id="C2W" from="C" to="W" numLanes="4" speed="16.67"/>
    <edge id="S2C" from="S" to="C" numLanes="2" speed="13.89"/>
    <edge id="C2N" from="C" to="N" numLanes="2" speed="13.89"/>
    <edge id="N2C" from="N" to="C" numLanes="2" speed="13.89"/>
    <edge id="C2S" from="C" to="S" numLanes="2" speed="13.89"/>
</edges>
