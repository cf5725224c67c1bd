<routes>
    <!-- 15% heavy vehicles: every flow draws its type from `mix` (85% cars, 10% trucks, 5% buses);
         flows first, then vehicles and trips in departure order -->
    <vTypeDistribution id="mix">
        <vType id="car" vClass="passenger" probability="0.85" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
        <vType id="truck" vClass="truck" probability="0.10" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
        <vType id="bus" vClass="bus" probability="0.05" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    </vTypeDistribution>
    <route id="EW" edges="E2C C2W"/>
    <route id="ES" edges="E2C C2S"/>
    <route id="WE" edges="W2C C2E"/>
    <route id="WN" edges="W2C C2N"/>
    <route id="NS" edges="N2C C2S"/>
    <route id="SN" edges="S2C C2N"/>
    <!-- east: 510 veh/h (right 60, through 360, left 90) -->
    <flow id="ew" type="mix" route="EW" begin="0" end="3600" vehsPerHour="360"/>
    <flow id="en" type="mix" begin="0" end="3600" from="E2C" to="C2N" period="exp(0.0167)"/>
    <flow id="es" type="mix" route="ES" begin="0" end="3600" probability="0.025"/>
    <!-- west: 510 veh/h -->
    <flow id="we" type="mix" route="WE" begin="0" end="3600" period="exp(0.1)"/>
    <flow id="ws" type="mix" begin="0" end="3600" from="W2C" to="C2S" vehsPerHour="60"/>
    <flow id="wn" type="mix" route="WN" begin="0" end="3600" probability="0.025"/>
    <!-- north: 160 veh/h (right 40, through 90, left 30) -->
    <flow id="ns" type="mix" route="NS" begin="0" end="3600" vehsPerHour="90"/>
    <flow id="nw" type="mix" begin="0" end="3600" from="N2C" to="C2W" probability="0.0111"/>
    <flow id="ne" type="mix" begin="0" end="3600" from="N2C" to="C2E" period="exp(0.0083)"/>
    <!-- south: 160 veh/h -->
    <flow id="sn" type="mix" route="SN" begin="0" end="3600" period="exp(0.025)"/>
    <flow id="se" type="mix" begin="0" end="3600" from="S2C" to="C2E" probability="0.0111"/>
    <flow id="sw" type="mix" begin="0" end="3600" from="S2C" to="C2W" vehsPerHour="30"/>
    <vehicle id="truck0" type="truck" route="EW" depart="0"/>
    <trip id="bus3" type="bus" depart="3" from="W2C" to="C2E"/>
    <vehicle id="truck900" type="truck" route="WN" depart="900" departLane="1"/>
    <trip id="car1800" type="car" depart="1800.5" from="N2C" to="C2S"/>
    <vehicle id="bus2700" type="bus" route="SN" depart="2700" departSpeed="max"/>
</routes>
