"""Baselines: the floor every inference method must beat."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tpinfer._validate import fraction, observation, positive_number
from tpinfer.demonstration import Demonstration, Prediction, as_demo_list, check_demonstrations, gripper_schedule
from tpinfer.errors import NotFittedError
from tpinfer.frames import Frame
from tpinfer.params import Params


class MeanTrajectory(Params):
    """The training mean of the robot's movement, whatever the human does (no inference).

    Args:
        reg: variance added to the per-step training covariance, in [m²], so that
            it is positive definite (default 1e-6 m², a 1 mm standard deviation).
        gripper_threshold: the gripper schedule is the per-step training mean of
            the gripper command thresholded at this value.

    Fitted attributes: ``mean_`` (T, D) in [m], ``cov_`` (T, D, D) in [m²]
    (unbiased sample covariance + ``reg`` I), ``gripper_`` (T,), ``steps_``, ``dim_``.
    """

    def __init__(self, reg: float = 1e-6, gripper_threshold: float = 0.5) -> None:
        self.reg = reg
        self.gripper_threshold = gripper_threshold

    def fit(self, demos: Sequence[Demonstration]) -> MeanTrajectory:
        """Store the mean and covariance of the training robot trajectories; return self."""
        reg = positive_number(self.reg, "reg (variance in m²)", "MeanTrajectory", allow_zero=True)
        threshold = fraction(self.gripper_threshold, "gripper_threshold", "MeanTrajectory")
        demos = as_demo_list(demos)
        T, D = check_demonstrations(demos, min_count=2)
        R = np.stack([d.robot for d in demos])
        self.mean_ = R.mean(axis=0)
        diff = R - self.mean_
        self.cov_ = np.einsum("ntd,nte->tde", diff, diff) / (len(demos) - 1) + reg * np.eye(D)
        self.gripper_ = gripper_schedule(demos, threshold=threshold)
        self.steps_, self.dim_ = T, D
        return self

    def predict(self, human, known_frames: Mapping[str, Frame] | None = None) -> Prediction:
        """The training mean; ``human`` is only checked for shape, ``known_frames`` ignored."""
        if not hasattr(self, "mean_"):
            raise NotFittedError("MeanTrajectory: call fit(demos) before predict")
        observation(human, "MeanTrajectory: human", self.steps_, self.dim_)
        return Prediction(robot=self.mean_.copy(), robot_cov=self.cov_.copy(), frames={},
                          gripper=self.gripper_.copy(), info={})


__all__ = ["MeanTrajectory"]
