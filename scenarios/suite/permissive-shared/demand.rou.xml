<routes>
    <!-- an hour of demand at a junction with single-lane approaches and netconvert's own
         two-phase program: each left turn shares its lane with the through and right
         movements, has a permissive green (`g`) beside the oncoming through traffic, waits
         inside the junction and holds up the vehicles behind it; dawdling and speed spread at
         SUMO's defaults, lane changes off (one lane per approach) -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <!-- north and south: 256 veh/h each, 36 of them turning left -->
    <flow id="ns" type="car" begin="0" end="3600" from="N2C" to="C2S" vehsPerHour="184"/>
    <flow id="nw" type="car" begin="0" end="3600" from="N2C" to="C2W" period="exp(0.0100)"/>
    <flow id="ne" type="car" begin="0" end="3600" from="N2C" to="C2E" vehsPerHour="36"/>
    <flow id="sn" type="car" begin="0" end="3600" from="S2C" to="C2N" period="exp(0.0511)"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" vehsPerHour="36"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" probability="0.0100"/>
    <!-- east and west: 200 veh/h each, 28 of them turning left -->
    <flow id="ew" type="car" begin="0" end="3600" from="E2C" to="C2W" vehsPerHour="144"/>
    <flow id="en" type="car" begin="0" end="3600" from="E2C" to="C2N" vehsPerHour="28"/>
    <flow id="es" type="car" begin="0" end="3600" from="E2C" to="C2S" period="exp(0.0078)"/>
    <flow id="we" type="car" begin="0" end="3600" from="W2C" to="C2E" probability="0.0400"/>
    <flow id="ws" type="car" begin="0" end="3600" from="W2C" to="C2S" vehsPerHour="28"/>
    <flow id="wn" type="car" begin="0" end="3600" from="W2C" to="C2N" vehsPerHour="28"/>
</routes>
