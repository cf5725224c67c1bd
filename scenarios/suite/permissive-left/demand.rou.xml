<routes>
    <!-- an hour of demand at a junction whose left turns have their own lane and a permissive
         green (`g`) beside the oncoming through traffic, then a short protected phase:
         dawdling and speed spread at SUMO's defaults, lane changes off (each movement has
         one lane) -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <!-- north and south: 520 veh/h each, 120 of them turning left -->
    <flow id="ns" type="car" begin="0" end="3600" from="N2C" to="C2S" vehsPerHour="340" departLane="best"/>
    <flow id="nw" type="car" begin="0" end="3600" from="N2C" to="C2W" period="exp(0.0167)" departLane="best"/>
    <flow id="ne" type="car" begin="0" end="3600" from="N2C" to="C2E" vehsPerHour="120" departLane="best"/>
    <flow id="sn" type="car" begin="0" end="3600" from="S2C" to="C2N" period="exp(0.0944)" departLane="best"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" vehsPerHour="60" departLane="best"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" probability="0.0333" departLane="best"/>
    <!-- east and west: 420 veh/h each, 90 of them turning left -->
    <flow id="ew" type="car" begin="0" end="3600" from="E2C" to="C2W" vehsPerHour="280" departLane="best"/>
    <flow id="en" type="car" begin="0" end="3600" from="E2C" to="C2N" vehsPerHour="50" departLane="best"/>
    <flow id="es" type="car" begin="0" end="3600" from="E2C" to="C2S" period="exp(0.025)" departLane="best"/>
    <flow id="we" type="car" begin="0" end="3600" from="W2C" to="C2E" probability="0.0778" departLane="best"/>
    <flow id="ws" type="car" begin="0" end="3600" from="W2C" to="C2S" vehsPerHour="50" departLane="best"/>
    <flow id="wn" type="car" begin="0" end="3600" from="W2C" to="C2N" vehsPerHour="90" departLane="best"/>
</routes>
