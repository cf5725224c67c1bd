<routes>
    <!-- flows first, then vehicles and trips in departure order -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="NS" edges="N2C C2S"/>
    <route id="NE" edges="N2C C2E"/>
    <route id="EW" edges="E2C C2W"/>
    <route id="EN" edges="E2C C2N"/>
    <route id="SN" edges="S2C C2N"/>
    <route id="WE" edges="W2C C2E"/>
    <route id="WN" edges="W2C C2N"/>
    <!-- north: 420 veh/h (right 60, through 260, left 100) -->
    <flow id="ns" type="car" route="NS" begin="0" end="3600" period="exp(0.0722)"/>
    <flow id="nw" type="car" begin="0" end="3600" from="N2C" to="C2W" vehsPerHour="60"/>
    <flow id="ne" type="car" route="NE" begin="0" end="3600" probability="0.0278"/>
    <!-- east: 490 veh/h (right 70, through 300, left 120) -->
    <flow id="ew" type="car" route="EW" begin="0" end="3600" vehsPerHour="300"/>
    <flow id="en" type="car" route="EN" begin="0" end="3600" probability="0.0194"/>
    <flow id="es" type="car" begin="0" end="3600" from="E2C" to="C2S" period="exp(0.0333)"/>
    <!-- south: 420 veh/h -->
    <flow id="sn" type="car" route="SN" begin="0" end="3600" probability="0.0722"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" period="exp(0.0167)"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" vehsPerHour="100"/>
    <!-- west: 490 veh/h -->
    <flow id="we" type="car" route="WE" begin="0" end="3600" period="exp(0.0833)"/>
    <flow id="ws" type="car" begin="0" end="3600" from="W2C" to="C2S" probability="0.0194"/>
    <flow id="wn" type="car" route="WN" begin="0" end="3600" vehsPerHour="120"/>
    <vehicle id="v0" type="car" route="EW" depart="0"/>
    <trip id="t5" type="car" depart="5" from="N2C" to="C2E" departLane="1"/>
    <vehicle id="v1000" type="car" route="WN" depart="1000" departLane="1" departSpeed="max"/>
    <trip id="t2000" type="car" depart="2000.5" from="S2C" to="C2N"/>
    <vehicle id="v3000" type="car" route="NS" depart="3000" departLane="0"/>
</routes>
