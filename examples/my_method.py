"""How to plug your own method into ``tpinfer-sim``: a nearest-demonstration baseline.

A method is any class with ``fit(demos)`` and ``predict(human)``:

- ``__init__`` takes keyword arguments with defaults; a spec sets them:
  ``examples/my_method.py:NearestDemo(follow=0.5)``.
- ``fit(demos)`` receives the training set, a list of
  :class:`tpinfer.Demonstration` (``.human`` and ``.robot`` (200, 3) world
  trajectories in [m], ``.gripper`` (200,) in [0, 1], ``.frames``
  ``{name: tpinfer.Frame}``, ``.duration`` [s], ``.meta``). Declare
  ``fit(self, demos, facts=None)`` to also get the task's facts
  (:class:`scenarios.tasks.facts.TaskFacts`: which frames are seats, objects,
  start frames such as the robot's own cup, and which are known).
- ``predict(human)`` receives the test demonstration's (200, 3) human
  trajectory. Declare ``predict(self, human, known_frames=None)`` to also get
  the frames known at prediction time (the seats and the start frames); every
  other frame (where the human put the cup) is for your method to infer.
- ``predict`` returns a :class:`tpinfer.Prediction`, or any object with
  ``.robot`` (T, 3) and optionally ``.gripper`` (T,), or a bare (T, 3) array;
  without a gripper schedule the training mean schedule is used.

The testbed hands your method copies: whatever it does to its arguments stays
in its own episode.

Run it (from the repository root) and sweep it against the recommended method::

    tpinfer-sim run cuppile --method examples/my_method.py:NearestDemo
    tpinfer-sim eval --tasks cuppile --protocols test2 \
        --methods tp-auto-rec,examples/my_method.py:NearestDemo --out out/mine

(``module:Class`` works too when the module is importable, e.g.
``--method examples.my_method:NearestDemo`` from the repository root.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Answer:
    """What :meth:`NearestDemo.predict` returns: a robot trajectory and a gripper schedule."""

    robot: np.ndarray  # (T, 3) world trajectory of the tracked point, in [m]
    gripper: np.ndarray  # (T,) 0 open, 1 closed


class NearestDemo:
    """Replay the robot movement of the training demonstration whose human movement is closest, moved to the
    new scene.

    After the robot's grasp the movement is moved with the human's end point (where the human put the
    cup: Cuppile's recording ends there; Drink's ends at the bottle put back), scaled by ``follow``
    (1: the robot's target moves with the human's); up to the grasp with the robot's own start frame
    when the task has one (its cup, a known frame from the task's facts), blended into the first move
    between the grasp and the middle of the movement. A baseline to show the interface: it knows
    nothing of the task's frames but their names.
    """

    def __init__(self, follow: float = 1.0) -> None:
        self.follow = follow

    def fit(self, demos, facts=None):
        if len(demos) < 1:
            raise ValueError("NearestDemo needs at least one demonstration")
        self.starts_ = tuple(facts.starts("robot")) if facts is not None else ()
        self.human_ = np.stack([d.human for d in demos])
        self.robot_ = np.stack([d.robot for d in demos])
        self.gripper_ = np.stack([d.gripper for d in demos])
        self.start_origins_ = [{n: d.frames[n].b for n in self.starts_ if n in d.frames} for d in demos]
        return self

    def predict(self, human, known_frames=None):
        human = np.asarray(human, dtype=np.float64)
        dist = np.sqrt(np.mean(np.sum((self.human_ - human[None]) ** 2, axis=2), axis=1))
        k = int(np.argmin(dist))
        place = self.follow * (human[-1] - self.human_[k, -1])
        place[2] = 0.0  # keep heights: the table does not move
        grasp = place  # no start frame (the robot takes what the human put down): one move throughout
        for name, origin in self.start_origins_[k].items():
            if known_frames and name in known_frames:
                grasp = np.asarray(known_frames[name].b) - origin  # the robot's own cup, where it stands now
        steps = len(human)
        closed = np.flatnonzero(self.gripper_[k] > 0.5)
        g = int(closed[0]) if closed.size else 0
        mid = max(g + 1, (g + steps) // 2)
        w = np.clip((np.arange(steps) - g) / (mid - g), 0.0, 1.0)[:, None]  # 0 up to the grasp, 1 from mid on
        shift = (1.0 - w) * grasp + w * place
        return Answer(robot=self.robot_[k] + shift, gripper=self.gripper_[k].copy())
