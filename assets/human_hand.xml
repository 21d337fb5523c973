<!-- The human's hand point: a kinematic (mocap) body; its origin is the replayed point (the centre
     of the grip: a carried cup's centre, a bottle's spout). Carried objects are welded to it
     (sim.human). The hand's safety volume and the rest of the body (forearm, upper arm, torso) are
     mocap capsules that sim.human_body adds and poses from this point; they are drawn translucent
     (group 3) and never make a physical contact (contype = conaffinity = 0). -->
<mujoco model="human_hand">
  <worldbody>
    <site name="point" pos="0 0 0" size="0.006" rgba="1 0.5 0 1" group="5"/>
  </worldbody>
</mujoco>
