<nodes>
  <node id="C" x="0" y="0" type="traffic_light"/>
  <node id="N" x="0.00" y="250.00"/>
  <node id="E" x="237.76" y="77.25"/>
  <node id="SE" x="146.95" y="-202.25"/>
  <node id="SW" x="-146.95" y="-202.25"/>
  <node id="W" x="-237.76" y="77.25"/>
</nodes>
