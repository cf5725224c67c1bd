<!-- split phasing, one approach at a time; links 0-2 N2C, 3-5 E2C, 6-8 S2C, 9-11 W2C (right, through, left) -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="18" state="GGGrrrrrrrrr" name="north"/>
        <phase duration="3" state="yyyrrrrrrrrr"/>
        <phase duration="24" state="rrrGGGrrrrrr" name="east"/>
        <phase duration="3" state="rrryyyrrrrrr"/>
        <phase duration="18" state="rrrrrrGGGrrr" name="south"/>
        <phase duration="3" state="rrrrrryyyrrr"/>
        <phase duration="24" state="rrrrrrrrrGGG" name="west"/>
        <phase duration="3" state="rrrrrrrrryyy"/>
    </tlLogic>
</additional>
