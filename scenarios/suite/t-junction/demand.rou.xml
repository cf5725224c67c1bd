<routes>
    <!-- flows (begin 0) first, then vehicles and trips in departure order: SUMO drops an element
         that departs before the one above it -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="WE" edges="W2C C2E"/>
    <route id="WS" edges="W2C C2S"/>
    <route id="EW" edges="E2C C2W"/>
    <route id="ES" edges="E2C C2S"/>
    <flow id="we" type="car" route="WE" begin="0" end="3600" vehsPerHour="700"/>
    <flow id="ws" type="car" route="WS" begin="0" end="3600" period="exp(0.04)"/>
    <flow id="ew" type="car" route="EW" begin="0" end="3600" vehsPerHour="650"/>
    <flow id="es" type="car" route="ES" begin="0" end="3600" probability="0.05"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" period="exp(0.03)"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" number="120"/>
    <vehicle id="early" type="car" route="WE" depart="1"/>
    <vehicle id="early2" type="car" route="EW" depart="2.5" departLane="0"/>
    <trip id="trip0" type="car" depart="5" from="S2C" to="C2W"/>
    <vehicle id="v900" type="car" route="WS" depart="900" departLane="0" departSpeed="max"/>
    <trip id="trip1800" type="car" depart="1800.5" from="E2C" to="C2S"/>
    <vehicle id="v2700" type="car" route="WE" depart="2700" departLane="1" departPos="base"/>
    <trip id="trip3000" type="car" depart="3000" from="W2C" to="C2E" departLane="best"/>
</routes>
