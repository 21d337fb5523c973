<!-- The room: floor, lights, cameras, contact and solver options (DESIGN.md "Physics settings known to work").
     World origin on the floor under the table centre; x along the table's 1.4 m side, y across, z up. -->
<mujoco model="tpinfer_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
    <default class="collision">
      <geom group="3" friction="1 0.005 0.0001" solref="0.005 1"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0.6 -1.0 2.6" dir="-0.25 0.4 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-1.0 1.0 2.4" dir="0.4 -0.4 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor" contype="1" conaffinity="1"/>
    <camera name="overview" pos="0.55 -1.1 1.6" xyaxes="0.848 0.530 -0.000 -0.230 0.367 0.901"/>
    <camera name="top" pos="0 0 2.3" xyaxes="1 0 0 0 1 0"/>
    <camera name="side" pos="0 -1.9 1.15" xyaxes="1 0 0 0 0.2 0.98"/>
  </worldbody>
</mujoco>
