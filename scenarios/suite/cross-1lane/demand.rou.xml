<routes>
    <!-- SUMO's default type, redefined with lane changing off; flows first, then vehicles and
         trips in departure order -->
    <vType id="DEFAULT_VEHTYPE" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="NS" edges="N2C C2S"/>
    <route id="EW" edges="E2C C2W"/>
    <route id="EN" edges="E2C C2N"/>
    <route id="SN" edges="S2C C2N"/>
    <route id="WS" edges="W2C C2S"/>
    <!-- north: 210 veh/h -->
    <flow id="ns" route="NS" begin="0" end="3600" vehsPerHour="130"/>
    <flow id="nw" begin="0" end="3600" from="N2C" to="C2W" period="exp(0.0111)"/>
    <flow id="ne" begin="0" end="3600" from="N2C" to="C2E" probability="0.0111"/>
    <!-- east: 300 veh/h -->
    <flow id="ew" route="EW" begin="0" end="3600" vehsPerHour="180"/>
    <flow id="en" route="EN" begin="0" end="3600" probability="0.0167"/>
    <flow id="es" begin="0" end="3600" from="E2C" to="C2S" period="exp(0.0167)"/>
    <!-- south: 210 veh/h -->
    <flow id="sn" route="SN" begin="0" end="3600" period="exp(0.0361)"/>
    <flow id="se" begin="0" end="3600" from="S2C" to="C2E" vehsPerHour="40"/>
    <flow id="sw" begin="0" end="3600" from="S2C" to="C2W" probability="0.0111"/>
    <!-- west: 300 veh/h -->
    <flow id="we" begin="0" end="3600" from="W2C" to="C2E" period="exp(0.05)"/>
    <flow id="ws" route="WS" begin="0" end="3600" vehsPerHour="60"/>
    <flow id="wn" begin="0" end="3600" from="W2C" to="C2N" probability="0.0167"/>
    <vehicle id="v0" route="NS" depart="0"/>
    <trip id="t3" depart="3" from="W2C" to="C2N"/>
    <vehicle id="v600" route="EN" depart="600.5" departSpeed="max"/>
    <trip id="t1500" depart="1500" from="S2C" to="C2E"/>
    <vehicle id="v2400" route="WS" depart="2400" departPos="base"/>
    <trip id="t3300" depart="3300" from="N2C" to="C2W"/>
</routes>
