<nodes>
  <node id="C" x="0" y="0" type="traffic_light"/>
  <node id="P" x="-200" y="0" type="priority"/>
  <node id="W" x="-450" y="0"/>
  <node id="M" x="-200" y="-200"/>
  <node id="E" x="250" y="0"/>
  <node id="S" x="0" y="-250"/>
  <node id="N" x="0" y="250"/>
</nodes>
