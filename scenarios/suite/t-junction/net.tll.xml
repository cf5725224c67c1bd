<!-- protected phases: links 0-1 E2C through, 2 E2C left, 3-4 S2C right/left, 5 W2C right, 6-7 W2C through -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="30" state="GGrrrGGG" name="east-west through"/>
        <phase duration="3"  state="GGrrryyy"/>
        <phase duration="12" state="GGGrrrrr" name="east left"/>
        <phase duration="3"  state="yyyrrrrr"/>
        <phase duration="20" state="rrrGGrrr" name="south"/>
        <phase duration="3"  state="rrryyrrr"/>
    </tlLogic>
</additional>
