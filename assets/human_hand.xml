<!-- The human's hand: a kinematic (mocap) body, visual only; its origin is the replayed point. -->
<mujoco model="human_hand">
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
  </default>
  <asset>
    <material name="skin" rgba="0.93 0.76 0.62 0.6"/>
  </asset>
  <worldbody>
    <geom name="palm" class="visual" type="ellipsoid" size="0.045 0.02 0.05" pos="0 -0.05 0.03" material="skin"/>
    <geom name="thumb" class="visual" type="capsule" fromto="0.03 -0.04 0.01 0.04 0.0 0.01" size="0.01" material="skin"/>
    <site name="point" pos="0 0 0" size="0.006" rgba="1 0.5 0 1" group="5"/>
  </worldbody>
</mujoco>
