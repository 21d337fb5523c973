<!-- A4 paper sheet (0.297 x 0.21 m, 0.5 mm), frame origin at the centre of its bottom face. -->
<mujoco model="paper">
  <asset>
    <material name="paper" rgba="0.97 0.97 0.95 1"/>
  </asset>
  <worldbody>
    <geom name="sheet" type="box" size="0.1485 0.105 0.00025" pos="0 0 0.00025" mass="0.005" material="paper" friction="0.3 0.005 0.0001"/>
    <site name="center" pos="0 0 0.0005" size="0.004" group="5"/>
  </worldbody>
</mujoco>
