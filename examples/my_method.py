"""How to plug your own method into ``tpinfer-sim``: a nearest-demonstration baseline.

A method is any class with ``fit(demos)`` and ``predict(human)``:

- ``__init__`` takes no arguments (give defaults to your parameters).
- ``fit(demos)`` receives the training set, a list of
  :class:`tpinfer.Demonstration` (``.human`` and ``.robot`` (200, 3) world
  trajectories in [m], ``.gripper`` (200,) in [0, 1], ``.frames``
  ``{name: tpinfer.Frame}``, ``.duration`` [s], ``.meta``). Under Test 1 it
  holds all nine demonstrations of a position, under Test 2 the eight others.
- ``predict(human)`` receives the test demonstration's (200, 3) human
  trajectory. Declare ``predict(self, human, known_frames=None)`` to also get
  the frames known at prediction time, ``{"human": Frame, "robot": Frame}``
  (the seats); every other frame (the cups) is for your method to infer.
- ``predict`` returns a :class:`tpinfer.Prediction`, or any object with
  ``.robot`` (T, 3) and optionally ``.gripper`` (T,), or a bare (T, 3) array;
  without a gripper schedule the training mean schedule is used.

Run it (from the repository root) and sweep it against the thesis' methods::

    tpinfer-sim run cuppile --method examples/my_method.py:NearestDemo
    tpinfer-sim eval --tasks cuppile --methods tp,examples/my_method.py:NearestDemo --out out/mine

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
    """Replay the robot movement of the training demonstration whose human movement is closest.

    The chosen robot trajectory is shifted by the difference between the
    observed and the chosen human end points, scaled by ``follow`` (1: move
    the robot's target with the human's).
    """

    def __init__(self, follow: float = 1.0) -> None:
        self.follow = follow

    def fit(self, demos):
        if len(demos) < 1:
            raise ValueError("NearestDemo needs at least one demonstration")
        self.human_ = np.stack([d.human for d in demos])
        self.robot_ = np.stack([d.robot for d in demos])
        self.gripper_ = np.stack([d.gripper for d in demos])
        return self

    def predict(self, human, known_frames=None):
        human = np.asarray(human, dtype=np.float64)
        dist = np.sqrt(np.mean(np.sum((self.human_ - human[None]) ** 2, axis=2), axis=1))
        k = int(np.argmin(dist))
        shift = self.follow * (human[-1] - self.human_[k, -1])
        shift[2] = 0.0  # keep heights: the table does not move
        return Answer(robot=self.robot_[k] + shift, gripper=self.gripper_[k].copy())
