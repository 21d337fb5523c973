<!-- Bottle: body r = 3.5 cm, h = 18 cm, neck r = 1.3 cm up to 25 cm, 400 g; spout site at the neck's top. -->
<mujoco model="bottle">
  <default>
    <default class="collision">
      <geom group="3" condim="4" friction="1 0.005 0.0001" solref="0.005 1"/>
    </default>
  </default>
  <asset>
    <material name="glass" rgba="0.2 0.6 0.3 0.9"/>
  </asset>
  <worldbody>
    <geom name="body" class="collision" type="cylinder" size="0.035 0.09" pos="0 0 0.09" mass="0.35" material="glass" group="0"/>
    <geom name="neck" class="collision" type="cylinder" size="0.013 0.035" pos="0 0 0.215" mass="0.05" material="glass" group="0"/>
    <site name="center" pos="0 0 0.1" size="0.004" group="5"/>
    <site name="spout" pos="0 0 0.25" size="0.004" group="5"/>
    <site name="base" pos="0 0 0" size="0.004" group="5"/>
  </worldbody>
</mujoco>
