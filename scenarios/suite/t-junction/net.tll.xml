<!-- protected phases; links: 0 E2C through, 1 E2C left (dedicated lane 1), 2-3 S2C right/left, 4 W2C right, 5-6 W2C through -->
<additional>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="30" state="GrrrGGG" name="east-west through"/>
        <phase duration="3"  state="Grrryyy"/>
        <phase duration="12" state="GGrrrrr" name="east through and left"/>
        <phase duration="3"  state="yyrrrrr"/>
        <phase duration="20" state="rrGGrrr" name="south"/>
        <phase duration="3"  state="rryyrrr"/>
    </tlLogic>
</additional>
