<!-- Tapered cup of the tower: r = 2.5 cm at the base, 3.5 cm at the rim, h = 9 cm, 100 g;
     a convex frustum (16-gon). Frame origin at the base centre; stood inverted (rim on the table) it carries a bridge. -->
<mujoco model="tapered_cup">
  <default>
    <default class="collision">
      <geom group="3" condim="4" friction="1 0.005 0.0001" solref="0.005 1"/>
    </default>
  </default>
  <asset>
    <material name="tapered" rgba="0.2 0.45 0.8 1"/>
    <mesh name="frustum" vertex="0.02500 0.00000 0.00000 0.02310 0.00957 0.00000 0.01768 0.01768 0.00000 0.00957 0.02310 0.00000 0.00000 0.02500 0.00000 -0.00957 0.02310 0.00000 -0.01768 0.01768 0.00000 -0.02310 0.00957 0.00000 -0.02500 0.00000 0.00000 -0.02310 -0.00957 0.00000 -0.01768 -0.01768 0.00000 -0.00957 -0.02310 0.00000 -0.00000 -0.02500 0.00000 0.00957 -0.02310 0.00000 0.01768 -0.01768 0.00000 0.02310 -0.00957 0.00000 0.03500 0.00000 0.09000 0.03234 0.01339 0.09000 0.02475 0.02475 0.09000 0.01339 0.03234 0.09000 0.00000 0.03500 0.09000 -0.01339 0.03234 0.09000 -0.02475 0.02475 0.09000 -0.03234 0.01339 0.09000 -0.03500 0.00000 0.09000 -0.03234 -0.01339 0.09000 -0.02475 -0.02475 0.09000 -0.01339 -0.03234 0.09000 -0.00000 -0.03500 0.09000 0.01339 -0.03234 0.09000 0.02475 -0.02475 0.09000 0.03234 -0.01339 0.09000"/>
  </asset>
  <worldbody>
    <geom name="body" class="collision" type="mesh" mesh="frustum" mass="0.1" material="tapered" group="0"/>
    <site name="center" pos="0 0 0.045" size="0.004" group="5"/>
    <site name="rim" pos="0 0 0.09" size="0.004" group="5"/>
    <site name="base" pos="0 0 0" size="0.004" group="5"/>
  </worldbody>
</mujoco>
