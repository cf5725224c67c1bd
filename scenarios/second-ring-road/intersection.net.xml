<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T01:19:07.372468+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="intersection.nod.xml"/>
        <edge-files value="intersection.edg.xml"/>
        <connection-files value="intersection.con.xml"/>
    </input>

    <output>
        <output-file value="intersection.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-500.00,-400.00,500.00,400.00" origBoundary="-500.00,-400.00,500.00,400.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="6.51" length="9.03" shape="-4.80,16.80 -5.15,14.35 -6.20,12.60 -7.95,11.55 -10.40,11.20"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="13.89" length="33.60" shape="-4.80,16.80 -4.80,-16.80"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="10.41" length="15.21" shape="-1.60,16.80 -0.85,8.75 1.40,3.00 2.10,2.36"/>
    </edge>
    <edge id=":C_14" function="internal">
        <lane id=":C_14_0" index="0" speed="10.41" length="9.52" shape="2.10,2.36 5.15,-0.45 10.40,-1.60"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="6.51" length="9.03" shape="10.40,11.20 7.95,11.55 6.20,12.60 5.15,14.35 4.80,16.80"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="16.67" length="20.80" shape="10.40,8.00 -10.40,8.00"/>
        <lane id=":C_4_1" index="1" speed="16.67" length="20.80" shape="10.40,4.80 -10.40,4.80"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" speed="10.41" length="9.30" shape="10.40,1.60 5.15,0.45 2.26,-2.21"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" speed="10.41" length="15.43" shape="2.26,-2.21 1.40,-3.00 -0.85,-8.75 -1.60,-16.80"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="6.51" length="9.03" shape="4.80,-16.80 5.15,-14.35 6.20,-12.60 7.95,-11.55 10.40,-11.20"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" speed="13.89" length="33.60" shape="4.80,-16.80 4.80,16.80"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" speed="10.41" length="15.21" shape="1.60,-16.80 0.85,-8.75 -1.40,-3.00 -2.10,-2.36"/>
    </edge>
    <edge id=":C_16" function="internal">
        <lane id=":C_16_0" index="0" speed="10.41" length="9.52" shape="-2.10,-2.36 -5.15,0.45 -10.40,1.60"/>
    </edge>
    <edge id=":C_10" function="internal">
        <lane id=":C_10_0" index="0" speed="6.51" length="9.03" shape="-10.40,-11.20 -7.95,-11.55 -6.20,-12.60 -5.15,-14.35 -4.80,-16.80"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" speed="16.67" length="20.80" shape="-10.40,-8.00 10.40,-8.00"/>
        <lane id=":C_11_1" index="1" speed="16.67" length="20.80" shape="-10.40,-4.80 10.40,-4.80"/>
    </edge>
    <edge id=":C_13" function="internal">
        <lane id=":C_13_0" index="0" speed="10.41" length="9.30" shape="-10.40,-1.60 -5.15,-0.45 -2.26,2.21"/>
    </edge>
    <edge id=":C_17" function="internal">
        <lane id=":C_17_0" index="0" speed="10.41" length="15.43" shape="-2.26,2.21 -1.40,3.00 0.85,8.75 1.60,16.80"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="-1">
        <lane id="C2E_0" index="0" speed="16.67" length="489.60" shape="10.40,-11.20 500.00,-11.20"/>
        <lane id="C2E_1" index="1" speed="16.67" length="489.60" shape="10.40,-8.00 500.00,-8.00"/>
        <lane id="C2E_2" index="2" speed="16.67" length="489.60" shape="10.40,-4.80 500.00,-4.80"/>
        <lane id="C2E_3" index="3" speed="16.67" length="489.60" shape="10.40,-1.60 500.00,-1.60"/>
    </edge>
    <edge id="C2N" from="C" to="N" priority="-1">
        <lane id="C2N_0" index="0" speed="13.89" length="383.20" shape="4.80,16.80 4.80,400.00"/>
        <lane id="C2N_1" index="1" speed="13.89" length="383.20" shape="1.60,16.80 1.60,400.00"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="-1">
        <lane id="C2S_0" index="0" speed="13.89" length="383.20" shape="-4.80,-16.80 -4.80,-400.00"/>
        <lane id="C2S_1" index="1" speed="13.89" length="383.20" shape="-1.60,-16.80 -1.60,-400.00"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="-1">
        <lane id="C2W_0" index="0" speed="16.67" length="489.60" shape="-10.40,11.20 -500.00,11.20"/>
        <lane id="C2W_1" index="1" speed="16.67" length="489.60" shape="-10.40,8.00 -500.00,8.00"/>
        <lane id="C2W_2" index="2" speed="16.67" length="489.60" shape="-10.40,4.80 -500.00,4.80"/>
        <lane id="C2W_3" index="3" speed="16.67" length="489.60" shape="-10.40,1.60 -500.00,1.60"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="-1">
        <lane id="E2C_0" index="0" speed="16.67" length="489.60" shape="500.00,11.20 10.40,11.20"/>
        <lane id="E2C_1" index="1" speed="16.67" length="489.60" shape="500.00,8.00 10.40,8.00"/>
        <lane id="E2C_2" index="2" speed="16.67" length="489.60" shape="500.00,4.80 10.40,4.80"/>
        <lane id="E2C_3" index="3" speed="16.67" length="489.60" shape="500.00,1.60 10.40,1.60"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="-1">
        <lane id="N2C_0" index="0" speed="13.89" length="383.20" shape="-4.80,400.00 -4.80,16.80"/>
        <lane id="N2C_1" index="1" speed="13.89" length="383.20" shape="-1.60,400.00 -1.60,16.80"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="-1">
        <lane id="S2C_0" index="0" speed="13.89" length="383.20" shape="4.80,-400.00 4.80,-16.80"/>
        <lane id="S2C_1" index="1" speed="13.89" length="383.20" shape="1.60,-400.00 1.60,-16.80"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="-1">
        <lane id="W2C_0" index="0" speed="16.67" length="489.60" shape="-500.00,-11.20 -10.40,-11.20"/>
        <lane id="W2C_1" index="1" speed="16.67" length="489.60" shape="-500.00,-8.00 -10.40,-8.00"/>
        <lane id="W2C_2" index="2" speed="16.67" length="489.60" shape="-500.00,-4.80 -10.40,-4.80"/>
        <lane id="W2C_3" index="3" speed="16.67" length="489.60" shape="-500.00,-1.60 -10.40,-1.60"/>
    </edge>

    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="31" state="GrrGGGgGrrGGGg"/>
        <phase duration="4"  state="yrryyygyrryyyg"/>
        <phase duration="6"  state="rrrrrrGrrrrrrG"/>
        <phase duration="4"  state="rrrrrryrrrrrry"/>
        <phase duration="31" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yygrrrryygrrrr"/>
        <phase duration="6"  state="rrGrrrrrrGrrrr"/>
        <phase duration="4"  state="rryrrrrrryrrrr"/>
    </tlLogic>

    <junction id="C" type="traffic_light" x="0.00" y="0.00" incLanes="N2C_0 N2C_1 E2C_0 E2C_1 E2C_2 E2C_3 S2C_0 S2C_1 W2C_0 W2C_1 W2C_2 W2C_3" intLanes=":C_0_0 :C_1_0 :C_14_0 :C_3_0 :C_4_0 :C_4_1 :C_15_0 :C_7_0 :C_8_0 :C_16_0 :C_10_0 :C_11_0 :C_11_1 :C_17_0" shape="-6.40,16.80 6.40,16.80 6.84,14.58 7.40,13.80 8.18,13.24 9.18,12.91 10.40,12.80 10.40,-12.80 8.18,-13.24 7.40,-13.80 6.84,-14.58 6.51,-15.58 6.40,-16.80 -6.40,-16.80 -6.84,-14.58 -7.40,-13.80 -8.18,-13.24 -9.18,-12.91 -10.40,-12.80 -10.40,12.80 -8.18,13.24 -7.40,13.80 -6.84,14.58 -6.51,15.58">
        <request index="0"  response="00000000000000" foes="00000000000000" cont="0"/>
        <request index="1"  response="11110000110000" foes="11111000110000" cont="0"/>
        <request index="2"  response="10000101110000" foes="10000101110000" cont="1"/>
        <request index="3"  response="00000000000000" foes="00000100000000" cont="0"/>
        <request index="4"  response="00000000000100" foes="10000100000110" cont="0"/>
        <request index="5"  response="00000000000100" foes="10000100000110" cont="0"/>
        <request index="6"  response="01101000000100" foes="01101100000100" cont="1"/>
        <request index="7"  response="00000000000000" foes="00000000000000" cont="0"/>
        <request index="8"  response="01100001111000" foes="01100001111100" cont="0"/>
        <request index="9"  response="11100001000010" foes="11100001000010" cont="1"/>
        <request index="10" response="00000000000000" foes="00000000000010" cont="0"/>
        <request index="11" response="00001000000000" foes="00001101000010" cont="0"/>
        <request index="12" response="00001000000000" foes="00001101000010" cont="0"/>
        <request index="13" response="00001000110100" foes="00001000110110" cont="1"/>
    </junction>
    <junction id="E" type="dead_end" x="500.00" y="0.00" incLanes="C2E_0 C2E_1 C2E_2 C2E_3" intLanes="" shape="500.00,0.00 500.00,-12.80 500.00,0.00"/>
    <junction id="N" type="dead_end" x="0.00" y="400.00" incLanes="C2N_0 C2N_1" intLanes="" shape="0.00,400.00 6.40,400.00 0.00,400.00"/>
    <junction id="S" type="dead_end" x="0.00" y="-400.00" incLanes="C2S_0 C2S_1" intLanes="" shape="0.00,-400.00 -6.40,-400.00 0.00,-400.00"/>
    <junction id="W" type="dead_end" x="-500.00" y="0.00" incLanes="C2W_0 C2W_1 C2W_2 C2W_3" intLanes="" shape="-500.00,0.00 -500.00,12.80 -500.00,0.00"/>

    <junction id=":C_14_0" type="internal" x="2.10" y="2.36" incLanes=":C_2_0 S2C_0" intLanes=":C_4_0 :C_4_1 :C_6_0 :C_8_0 :C_13_0"/>
    <junction id=":C_15_0" type="internal" x="2.26" y="-2.21" incLanes=":C_6_0 W2C_0 W2C_1 W2C_2" intLanes=":C_1_0 :C_2_0 :C_8_0 :C_9_0 :C_10_0 :C_11_0 :C_11_1"/>
    <junction id=":C_16_0" type="internal" x="-2.10" y="-2.36" incLanes=":C_9_0 N2C_0" intLanes=":C_1_0 :C_6_0 :C_11_0 :C_11_1 :C_13_0"/>
    <junction id=":C_17_0" type="internal" x="-2.26" y="2.21" incLanes=":C_13_0 E2C_0 E2C_1 E2C_2" intLanes=":C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_4_1 :C_8_0 :C_9_0"/>

    <connection from="E2C" to="C2N" fromLane="0" toLane="0" via=":C_3_0" tl="C" linkIndex="3" dir="r" state="O"/>
    <connection from="E2C" to="C2W" fromLane="1" toLane="1" via=":C_4_0" tl="C" linkIndex="4" dir="s" state="O"/>
    <connection from="E2C" to="C2W" fromLane="2" toLane="2" via=":C_4_1" tl="C" linkIndex="5" dir="s" state="O"/>
    <connection from="E2C" to="C2S" fromLane="3" toLane="1" via=":C_6_0" tl="C" linkIndex="6" dir="l" state="o"/>
    <connection from="N2C" to="C2W" fromLane="0" toLane="0" via=":C_0_0" tl="C" linkIndex="0" dir="r" state="O"/>
    <connection from="N2C" to="C2S" fromLane="0" toLane="0" via=":C_1_0" tl="C" linkIndex="1" dir="s" state="o"/>
    <connection from="N2C" to="C2E" fromLane="1" toLane="3" via=":C_2_0" tl="C" linkIndex="2" dir="l" state="o"/>
    <connection from="S2C" to="C2E" fromLane="0" toLane="0" via=":C_7_0" tl="C" linkIndex="7" dir="r" state="O"/>
    <connection from="S2C" to="C2N" fromLane="0" toLane="0" via=":C_8_0" tl="C" linkIndex="8" dir="s" state="o"/>
    <connection from="S2C" to="C2W" fromLane="1" toLane="3" via=":C_9_0" tl="C" linkIndex="9" dir="l" state="o"/>
    <connection from="W2C" to="C2S" fromLane="0" toLane="0" via=":C_10_0" tl="C" linkIndex="10" dir="r" state="O"/>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1" via=":C_11_0" tl="C" linkIndex="11" dir="s" state="O"/>
    <connection from="W2C" to="C2E" fromLane="2" toLane="2" via=":C_11_1" tl="C" linkIndex="12" dir="s" state="O"/>
    <connection from="W2C" to="C2N" fromLane="3" toLane="1" via=":C_13_0" tl="C" linkIndex="13" dir="l" state="o"/>

    <connection from=":C_0" to="C2W" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_2" to="C2E" fromLane="0" toLane="3" via=":C_14_0" dir="l" state="m"/>
    <connection from=":C_14" to="C2E" fromLane="0" toLane="3" dir="l" state="M"/>
    <connection from=":C_3" to="C2N" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_4" to="C2W" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_4" to="C2W" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":C_6" to="C2S" fromLane="0" toLane="1" via=":C_15_0" dir="l" state="m"/>
    <connection from=":C_15" to="C2S" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_7" to="C2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_8" to="C2N" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_9" to="C2W" fromLane="0" toLane="3" via=":C_16_0" dir="l" state="m"/>
    <connection from=":C_16" to="C2W" fromLane="0" toLane="3" dir="l" state="M"/>
    <connection from=":C_10" to="C2S" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_11" to="C2E" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_11" to="C2E" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":C_13" to="C2N" fromLane="0" toLane="1" via=":C_17_0" dir="l" state="m"/>
    <connection from=":C_17" to="C2N" fromLane="0" toLane="1" dir="l" state="M"/>

</net>
