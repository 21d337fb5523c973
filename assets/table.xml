<!-- Table of appendix A: 1.4 x 0.7 m top at z = 0.75 m; the frame origin is on the floor under its centre. -->
<mujoco model="table">
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
    <default class="collision">
      <geom group="3" friction="1 0.005 0.0001" solref="0.005 1"/>
    </default>
  </default>
  <asset>
    <material name="wood" rgba="0.62 0.47 0.33 1"/>
    <material name="leg" rgba="0.3 0.3 0.32 1"/>
  </asset>
  <worldbody>
    <geom name="top" class="collision" type="box" size="0.7 0.35 0.02" pos="0 0 0.73" material="wood" group="0"/>
    <geom name="leg1" class="visual" type="box" size="0.025 0.025 0.355" pos="0.65 0.30 0.355" material="leg"/>
    <geom name="leg2" class="visual" type="box" size="0.025 0.025 0.355" pos="-0.65 0.30 0.355" material="leg"/>
    <geom name="leg3" class="visual" type="box" size="0.025 0.025 0.355" pos="0.65 -0.30 0.355" material="leg"/>
    <geom name="leg4" class="visual" type="box" size="0.025 0.025 0.355" pos="-0.65 -0.30 0.355" material="leg"/>
    <site name="top_centre" pos="0 0 0.75" size="0.005" group="5"/>
  </worldbody>
</mujoco>
