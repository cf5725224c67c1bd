<routes>
    <!-- flows first, then vehicles and trips in departure order -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <route id="N_W" edges="N2C C2W"/>
    <route id="N_SW" edges="N2C C2SW"/>
    <route id="N_SE" edges="N2C C2SE"/>
    <route id="E_W" edges="E2C C2W"/>
    <route id="E_SW" edges="E2C C2SW"/>
    <route id="E_SE" edges="E2C C2SE"/>
    <route id="SE_E" edges="SE2C C2E"/>
    <route id="SE_SW" edges="SE2C C2SW"/>
    <route id="SW_SE" edges="SW2C C2SE"/>
    <route id="SW_E" edges="SW2C C2E"/>
    <route id="SW_N" edges="SW2C C2N"/>
    <route id="W_SE" edges="W2C C2SE"/>
    <route id="W_E" edges="W2C C2E"/>
    <route id="W_N" edges="W2C C2N"/>
    <!-- N: 180 veh/h -->
    <flow id="n_w" type="car" route="N_W" begin="0" end="3600" vehsPerHour="40"/>
    <flow id="n_sw" type="car" route="N_SW" begin="0" end="3600" period="exp(0.0125)"/>
    <flow id="n_se" type="car" route="N_SE" begin="0" end="3600" probability="0.0167"/>
    <flow id="n_e" type="car" from="N2C" to="C2E" begin="0" end="3600" period="exp(0.0097)"/>
    <!-- E: 210 veh/h -->
    <flow id="e_n" type="car" from="E2C" to="C2N" begin="0" end="3600" vehsPerHour="40"/>
    <flow id="e_w" type="car" route="E_W" begin="0" end="3600" probability="0.0194"/>
    <flow id="e_sw" type="car" route="E_SW" begin="0" end="3600" vehsPerHour="60"/>
    <flow id="e_se" type="car" route="E_SE" begin="0" end="3600" period="exp(0.0111)"/>
    <!-- SE: 180 veh/h -->
    <flow id="se_e" type="car" route="SE_E" begin="0" end="3600" probability="0.0111"/>
    <flow id="se_n" type="car" from="SE2C" to="C2N" begin="0" end="3600" period="exp(0.0139)"/>
    <flow id="se_w" type="car" from="SE2C" to="C2W" begin="0" end="3600" vehsPerHour="50"/>
    <flow id="se_sw" type="car" route="SE_SW" begin="0" end="3600" probability="0.0111"/>
    <!-- SW: 180 veh/h -->
    <flow id="sw_se" type="car" route="SW_SE" begin="0" end="3600" vehsPerHour="40"/>
    <flow id="sw_e" type="car" route="SW_E" begin="0" end="3600" period="exp(0.0139)"/>
    <flow id="sw_n" type="car" route="SW_N" begin="0" end="3600" probability="0.0153"/>
    <flow id="sw_w" type="car" from="SW2C" to="C2W" begin="0" end="3600" period="exp(0.0097)"/>
    <!-- W: 210 veh/h -->
    <flow id="w_sw" type="car" from="W2C" to="C2SW" begin="0" end="3600" vehsPerHour="40"/>
    <flow id="w_se" type="car" route="W_SE" begin="0" end="3600" probability="0.0139"/>
    <flow id="w_e" type="car" route="W_E" begin="0" end="3600" vehsPerHour="80"/>
    <flow id="w_n" type="car" route="W_N" begin="0" end="3600" period="exp(0.0111)"/>
    <vehicle id="v0" type="car" route="N_SE" depart="0"/>
    <trip id="t1" type="car" depart="1" from="SE2C" to="C2W"/>
    <vehicle id="v700" type="car" route="W_E" depart="700.5" departSpeed="max"/>
    <trip id="t1600" type="car" depart="1600" from="E2C" to="C2SW"/>
    <vehicle id="v2800" type="car" route="E_SE" depart="2800" departPos="base"/>
</routes>
