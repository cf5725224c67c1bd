<routes>
    <!-- flows (begin 0) first, then vehicles and trips, then the second half hour's flows, each
         in departure order: SUMO drops an element that departs before the one above it -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="NS" edges="N2C C2S"/>
    <route id="NE" edges="N2C C2E"/>
    <route id="EW" edges="E2C C2W"/>
    <route id="SN" edges="S2C C2N"/>
    <route id="WE" edges="W2C C2E"/>
    <route id="WS" edges="W2C C2S"/>
    <!-- north: 370 veh/h -->
    <flow id="ns" type="car" route="NS" begin="0" end="3600" vehsPerHour="250"/>
    <flow id="nw" type="car" begin="0" end="3600" from="N2C" to="C2W" probability="0.0167"/>
    <flow id="ne" type="car" route="NE" begin="0" end="3600" period="exp(0.0167)"/>
    <!-- east: 540 veh/h (through: 300 veh/h, then 420 veh/h from 1800 s) -->
    <flow id="ew1" type="car" route="EW" begin="0" end="1800" vehsPerHour="300"/>
    <flow id="en" type="car" begin="0" end="3600" from="E2C" to="C2N" period="exp(0.025)"/>
    <flow id="es" type="car" begin="0" end="3600" from="E2C" to="C2S" probability="0.025"/>
    <!-- south: 370 veh/h -->
    <flow id="sn" type="car" route="SN" begin="0" end="3600" period="exp(0.0694)"/>
    <flow id="se" type="car" begin="0" end="3600" from="S2C" to="C2E" vehsPerHour="60"/>
    <flow id="sw" type="car" begin="0" end="3600" from="S2C" to="C2W" probability="0.0167"/>
    <!-- west: 540 veh/h -->
    <flow id="we" type="car" route="WE" begin="0" end="3600" probability="0.1"/>
    <flow id="ws" type="car" route="WS" begin="0" end="3600" vehsPerHour="90"/>
    <flow id="wn" type="car" begin="0" end="3600" from="W2C" to="C2N" period="exp(0.025)"/>
    <vehicle id="v1" type="car" route="WE" depart="1" departLane="1"/>
    <vehicle id="v2" type="car" route="WE" depart="1" departLane="0"/>
    <trip id="t4" type="car" depart="4" from="N2C" to="C2E" departLane="1"/>
    <vehicle id="v1200" type="car" route="EW" depart="1200" departLane="free"/>
    <trip id="t1799" type="car" depart="1799" from="S2C" to="C2W"/>
    <flow id="ew2" type="car" route="EW" begin="1800" end="3600" vehsPerHour="420"/>
    <vehicle id="v2500" type="car" route="NS" depart="2500.5" departLane="0" departSpeed="desired"/>
    <trip id="t3000" type="car" depart="3000" from="E2C" to="C2N"/>
</routes>
