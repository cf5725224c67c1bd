<!-- leading protected lefts; N2C/S2C: lane 0 right, lane 1 through, lane 2 left (links 0-2, 7-9); E2C/W2C: lane 0 right and through, lane 1 through, lane 2 left (links 3-6, 10-13) -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="10" state="rrGrrrrrrGrrrr" name="north-south left"/>
        <phase duration="3" state="rryrrrrrryrrrr"/>
        <phase duration="22" state="GGrrrrrGGrrrrr" name="north-south through and right"/>
        <phase duration="3" state="yyrrrrryyrrrrr"/>
        <phase duration="12" state="rrrrrrGrrrrrrG" name="east-west left"/>
        <phase duration="3" state="rrrrrryrrrrrry"/>
        <phase duration="28" state="rrrGGGrrrrGGGr" name="east-west through and right"/>
        <phase duration="3" state="rrryyyrrrryyyr"/>
    </tlLogic>
</additional>
