<!-- split phasing; per approach: right and through from lane 0, through and left from lane 1 (links 0-3 N2C, 4-7 E2C, 8-11 S2C, 12-15 W2C) -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="18" state="GGGGrrrrrrrrrrrr" name="north"/>
        <phase duration="3" state="yyyyrrrrrrrrrrrr"/>
        <phase duration="24" state="rrrrGGGGrrrrrrrr" name="east"/>
        <phase duration="3" state="rrrryyyyrrrrrrrr"/>
        <phase duration="18" state="rrrrrrrrGGGGrrrr" name="south"/>
        <phase duration="3" state="rrrrrrrryyyyrrrr"/>
        <phase duration="24" state="rrrrrrrrrrrrGGGG" name="west"/>
        <phase duration="3" state="rrrrrrrrrrrryyyy"/>
    </tlLogic>
</additional>
