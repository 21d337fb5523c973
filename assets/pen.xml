<!-- Pen: a tool mounted rigidly in the Jaco hand (signature task), or a free object. Frame origin at the tip;
     the pen extends 14 cm along +z. Only the tip sphere collides (with margin = gap = 2 mm: touching is detected
     up to 2 mm before force builds). -->
<mujoco model="pen">
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
  </default>
  <asset>
    <material name="pen" rgba="0.1 0.1 0.5 1"/>
  </asset>
  <worldbody>
    <geom name="shaft" class="visual" type="capsule" fromto="0 0 0.012 0 0 0.14" size="0.005" mass="0.01" material="pen"/>
    <geom name="tip" type="sphere" size="0.003" pos="0 0 0.003" mass="0.002" material="pen" condim="3" margin="0.002" gap="0.002" friction="0.3 0.005 0.0001" group="0"/>
    <site name="tip" pos="0 0 0" size="0.003" group="5"/>
  </worldbody>
</mujoco>
