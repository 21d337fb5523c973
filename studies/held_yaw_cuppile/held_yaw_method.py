"""A user method for Cuppile: tp-em with the round cup's yaw held (``TPInference(held_yaw=...)``).

    tpinfer-sim eval --tasks cuppile --methods tp-em,examples/held_yaw_method.py:TPEMHeldYaw --protocols test2

The cup frame's yaw is held at the human frame's yaw plus the training demonstrations'
mean offset and only its origin is fitted (:mod:`tpinfer.held_yaw`); the rest is the
registered ``tp-em`` as Cuppile configures it (yaw-only frames, λ by leave-one-out, the
robot model sees the robot's own cup). Only for tasks whose object is round and whose
frames are ``human`` / ``object`` (Cuppile).
"""

from __future__ import annotations

from tpinfer import TPInferenceEM


class TPEMHeldYaw(TPInferenceEM):
    """``tp-em`` on Cuppile with ``held_yaw={"object": "human"}``."""

    def __init__(self) -> None:
        super().__init__(human_frames=("human", "object"), robot_frames=("robot", "robot_cup", "object"),
                         planar_axis="z", reg="auto", held_yaw={"object": "human"})
