"""Execution: play any robot trajectory in the physical scene of a demonstration.

The one place where a task's typed description of a demonstration becomes a
simulator call: the task's scene, human replay, robot plan and predicates go
to :func:`sim.episode.execute_plan`, optionally with a video observer. The
protocol (:func:`scenarios.protocol.simulate`), ``tpinfer-sim execute`` and
the validity checks all run episodes through :func:`execute_trajectory`.
"""

from __future__ import annotations

import numpy as np


def execute_trajectory(task, demo, robot, gripper, seed: int = 0, video: str | None = None,
                       *, settle_s: float = 1.0, compensate_in_hand: bool = False, observers=()):
    """Play a (T, 3) robot trajectory and (T,) gripper schedule in the scene of ``demo``.

    The scene holds the demonstration's objects at their start poses, the
    human replay puts them where the human put them, then the Jaco tracks
    ``robot`` (the task's tracked point: held cup centre or pen tip) over the
    demonstration's robot duration, and the task's predicates score it.

    Args:
        task: a :class:`scenarios.tasks.base.Task`.
        demo: the demonstration whose scene is used.
        robot: (T, 3) world trajectory, in [m] (any T >= 2).
        gripper: (T,) gripper command in [0, 1].
        seed: seed of any random draw of the episode (the physics itself is
            deterministic); recorded in the result's ``info``.
        video: optional MP4 path to render the episode to.
        settle_s: settling time between the human and the robot, in [s].
        compensate_in_hand: declared controller option (see sim.types.RobotPlan).
        observers: extra ``(callback(episode), rate_hz)`` pairs called while the
            episode runs (the interactive viewer of ``tpinfer-sim view``).

    Returns:
        sim.types.EpisodeResult.
    """
    plan = task.robot_plan(robot, gripper, demo)
    if compensate_in_hand:
        from dataclasses import replace

        plan = replace(plan, compensate_in_hand=True)
    res = execute_with_video(task, demo, plan, video, observers, settle_s=settle_s)
    res.info.setdefault("seed", int(seed))
    return res


def execute_with_video(task, demo, plan, video: str | None, observers=(), **kwargs):
    """:func:`sim.episode.execute_plan` of ``plan`` in ``demo``'s scene, rendered into ``video`` when given
    (the planned path drawn in); ``kwargs`` go to ``execute_plan`` (``settle_s``, ``robot_start_s``)."""
    from sim.episode import execute_plan

    observers = list(observers)
    video_obs = None
    if video is not None:
        from sim.render import VideoObserver

        video_obs = VideoObserver(video, polylines={"planned": np.asarray(plan.points)})
        observers.append((video_obs, video_obs.hz))
    try:
        return execute_plan(task.scene(demo), human=task.human_replay(demo), plan=plan,
                            predicates=task.predicates(demo), observers=tuple(observers), **kwargs)
    finally:
        if video_obs is not None:
            video_obs.close()
