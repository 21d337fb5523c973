<!-- Solid cup: cylinder r = 3 cm, h = 9 cm, 100 g; frame origin at the bottom centre. -->
<mujoco model="cup">
  <default>
    <default class="collision">
      <geom group="3" condim="4" friction="1 0.005 0.0001" solref="0.005 1"/>
    </default>
  </default>
  <asset>
    <material name="cup" rgba="0.85 0.25 0.2 1"/>
  </asset>
  <worldbody>
    <geom name="body" class="collision" type="cylinder" size="0.03 0.045" pos="0 0 0.045" mass="0.1" material="cup" group="0"/>
    <site name="center" pos="0 0 0.045" size="0.004" group="5"/>
    <site name="rim" pos="0 0 0.09" size="0.004" group="5"/>
    <site name="base" pos="0 0 0" size="0.004" group="5"/>
  </worldbody>
</mujoco>
