<routes>
    <!-- an hour of demand on an approach network: a minor road (M2P) joins the major road
         (W2P) at priority junction P, 200 m before the light C; its vehicles yield to the major
         stream and merge in its gaps. Routes run over three edges and both junctions; dawdling
         and speed spread at SUMO's defaults, lane changes off (one lane per edge) -->
    <vType id="car" vClass="passenger" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
    <!-- the major road: 400 veh/h -->
    <flow id="we" type="car" begin="0" end="3600" vehsPerHour="300"><route edges="W2P P2C C2E"/></flow>
    <flow id="wn" type="car" begin="0" end="3600" period="exp(0.0278)"><route edges="W2P P2C C2N"/></flow>
    <!-- the minor road: 180 veh/h -->
    <flow id="me" type="car" begin="0" end="3600" vehsPerHour="100"><route edges="M2P P2C C2E"/></flow>
    <flow id="mn" type="car" begin="0" end="3600" probability="0.0222"><route edges="M2P P2C C2N"/></flow>
    <!-- the light's other approach: 300 veh/h -->
    <flow id="se" type="car" begin="0" end="3600" vehsPerHour="120"><route edges="S2C C2E"/></flow>
    <flow id="sn" type="car" begin="0" end="3600" period="exp(0.05)"><route edges="S2C C2N"/></flow>
</routes>
