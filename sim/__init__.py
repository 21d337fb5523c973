"""sim: the MuJoCo side of the testbed (scene, human replay, robot tracking, predicates, video).

``sim`` imports neither ``tpinfer`` nor ``scenarios``; it takes the plain
dataclasses of :mod:`sim.types` and returns an :class:`sim.types.EpisodeResult`.
"""

from sim.types import Carry, EpisodeResult, HumanReplay, ObjectSpec, RobotPlan, SceneSpec

__all__ = ["Carry", "EpisodeResult", "HumanReplay", "ObjectSpec", "RobotPlan", "SceneSpec"]
