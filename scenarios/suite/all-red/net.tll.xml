<!-- protected lefts, unequal yellows (3, 4, 4, 3 s) and all-red clearances (2, 1, 3, 2 s); per approach: lane 0 right and through, lane 1 left (links 0-2 N2C, 3-5 E2C, 6-8 S2C, 9-11 W2C) -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="24" state="GGrrrrGGrrrr" name="north-south through and right"/>
        <phase duration="3" state="yyrrrryyrrrr"/>
        <phase duration="2" state="rrrrrrrrrrrr"/>
        <phase duration="10" state="rrGrrrrrGrrr" name="north-south left"/>
        <phase duration="4" state="rryrrrrryrrr"/>
        <phase duration="1" state="rrrrrrrrrrrr"/>
        <phase duration="28" state="rrrGGrrrrGGr" name="east-west through and right"/>
        <phase duration="4" state="rrryyrrrryyr"/>
        <phase duration="3" state="rrrrrrrrrrrr"/>
        <phase duration="12" state="rrrrrGrrrrrG" name="east-west left"/>
        <phase duration="3" state="rrrrryrrrrry"/>
        <phase duration="2" state="rrrrrrrrrrrr"/>
    </tlLogic>
</additional>
