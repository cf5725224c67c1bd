<routes>
    <!-- flows first, then vehicles and trips in departure order -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="NS" edges="N2C C2S"/>
    <route id="NE" edges="N2C C2E"/>
    <route id="EW" edges="E2C C2W"/>
    <route id="ES" edges="E2C C2S"/>
    <route id="SN" edges="S2C C2N"/>
    <route id="WE" edges="W2C C2E"/>
    <!-- north: 510 veh/h (right 100, through 300, left 110) -->
    <flow id="ns" type="car" route="NS" begin="0" end="3600" vehsPerHour="300"/>
    <flow id="nw" type="car" begin="0" end="3600" from="N2C" to="C2W" period="exp(0.0278)"/>
    <flow id="ne" type="car" route="NE" begin="0" end="3600" probability="0.0306"/>
    <!-- east: 840 veh/h (right 100, through 600, left 140) -->
    <flow id="ew" type="car" route="EW" begin="0" end="3600" period="exp(0.1667)"/>
    <flow id="en" type="car" begin="0" end="3600" from="E2C" to="C2N" vehsPerHour="100"/>
    <flow id="es" type="car" route="ES" begin="0" end="3600" probability="0.0389"/>
    <!-- south: 510 veh/h -->
    <flow id="sn" type="car" route="SN" begin="0" end="3600" probability="0.0833"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" vehsPerHour="100"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" period="exp(0.0306)"/>
    <!-- west: 840 veh/h -->
    <flow id="we" type="car" route="WE" begin="0" end="3600" vehsPerHour="600"/>
    <flow id="ws" type="car" begin="0" end="3600" from="W2C" to="C2S" probability="0.0278"/>
    <flow id="wn" type="car" begin="0" end="3600" from="W2C" to="C2N" period="exp(0.0389)"/>
    <vehicle id="v2" type="car" route="NE" depart="2" departLane="2"/>
    <trip id="t2" type="car" depart="2" from="E2C" to="C2N" departLane="0"/>
    <vehicle id="v10" type="car" route="EW" depart="10" departLane="1" departSpeed="0"/>
    <trip id="t900" type="car" depart="900" from="S2C" to="C2E"/>
    <vehicle id="v1800" type="car" route="ES" depart="1800" departLane="best" departSpeed="max"/>
    <trip id="t2700" type="car" depart="2700.5" from="W2C" to="C2E" departLane="1"/>
    <vehicle id="v3500" type="car" route="SN" depart="3500"/>
</routes>
