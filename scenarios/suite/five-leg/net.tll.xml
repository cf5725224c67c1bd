<!-- split phasing over five one-lane legs; links 0-3 N2C, 4-7 E2C, 8-11 SE2C, 12-15 SW2C, 16-19 W2C -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="14" state="GGGGrrrrrrrrrrrrrrrr" name="north"/>
        <phase duration="3" state="yyyyrrrrrrrrrrrrrrrr"/>
        <phase duration="16" state="rrrrGGGGrrrrrrrrrrrr" name="east"/>
        <phase duration="3" state="rrrryyyyrrrrrrrrrrrr"/>
        <phase duration="14" state="rrrrrrrrGGGGrrrrrrrr" name="south-east"/>
        <phase duration="3" state="rrrrrrrryyyyrrrrrrrr"/>
        <phase duration="14" state="rrrrrrrrrrrrGGGGrrrr" name="south-west"/>
        <phase duration="3" state="rrrrrrrrrrrryyyyrrrr"/>
        <phase duration="16" state="rrrrrrrrrrrrrrrrGGGG" name="west"/>
        <phase duration="3" state="rrrrrrrrrrrrrrrryyyy"/>
    </tlLogic>
</additional>
