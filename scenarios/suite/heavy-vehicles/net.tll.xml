<!-- E2C/W2C: lane 0 right and through, lane 1 left (protected); N2C/S2C one lane, split (links 0-2 N2C, 3-5 E2C, 6-8 S2C, 9-11 W2C) -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="28" state="rrrGGrrrrGGr" name="east-west through and right"/>
        <phase duration="3" state="rrryyrrrryyr"/>
        <phase duration="10" state="rrrrrGrrrrrG" name="east-west left"/>
        <phase duration="3" state="rrrrryrrrrry"/>
        <phase duration="14" state="GGGrrrrrrrrr" name="north"/>
        <phase duration="3" state="yyyrrrrrrrrr"/>
        <phase duration="14" state="rrrrrrGGGrrr" name="south"/>
        <phase duration="3" state="rrrrrryyyrrr"/>
    </tlLogic>
</additional>
