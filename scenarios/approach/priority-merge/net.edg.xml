<edges>
  <edge id="W2P" from="W" to="P" numLanes="1" speed="13.89" priority="3"/>
  <edge id="M2P" from="M" to="P" numLanes="1" speed="13.89" priority="1"/>
  <edge id="P2C" from="P" to="C" numLanes="1" speed="13.89" priority="3"/>
  <edge id="C2E" from="C" to="E" numLanes="1" speed="13.89" priority="3"/>
  <edge id="S2C" from="S" to="C" numLanes="1" speed="13.89"/>
  <edge id="C2N" from="C" to="N" numLanes="1" speed="13.89"/>
</edges>
