"""Demonstrations, predictions and time normalisation.

A trajectory is a float64 (T, D) array, D = 2 or 3. Methods work on
time-normalised trajectories of ``T = 200`` steps (the thesis' resolution,
:data:`DEFAULT_STEPS`); :func:`resample` brings any recording there.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tpinfer._validate import as_float_array, as_trajectory, fraction, integer, require_finite
from tpinfer.errors import InsufficientDataError, ParameterError, ShapeError, UnknownFrameError
from tpinfer.frames import Frame

#: Time steps of a time-normalised trajectory (the thesis uses 200).
DEFAULT_STEPS = 200


def resample(x, steps: int = DEFAULT_STEPS) -> np.ndarray:
    """Resample a (T', D) (or (T',)) array to ``steps`` samples on normalised time [0, 1].

    Linear interpolation between the samples; the first and last samples are
    kept exactly.
    """
    arr = as_float_array(x, "resample", "a (T, D) or (T,) array")
    if arr.ndim not in (1, 2) or arr.shape[0] < 2:
        raise ShapeError(f"resample: expected a (T, D) or (T,) array with T >= 2, got shape {arr.shape}")
    _check_steps(steps, "resample")
    require_finite(arr, "resample input")
    return resample_checked(arr, steps)


def resample_checked(arr: np.ndarray, steps: int) -> np.ndarray:
    """:func:`resample` of an array already checked: a finite float64 (T', D) or (T',) array, T' >= 2, steps >= 2."""
    src = _unit_grid(int(arr.shape[0]))
    dst = _unit_grid(int(steps))
    if arr.ndim == 1:
        return np.interp(dst, src, arr)
    out = np.empty((steps, arr.shape[1]))
    for d in range(arr.shape[1]):
        out[:, d] = np.interp(dst, src, arr[:, d])
    return out


@functools.lru_cache(maxsize=64)
def _unit_grid(n: int) -> np.ndarray:
    """``numpy.linspace(0, 1, n)``, read-only, computed once per n (a prediction resamples onto a few n)."""
    grid = np.linspace(0.0, 1.0, n)
    grid.setflags(write=False)
    return grid


def _check_steps(steps, who: str) -> int:
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 2:
        raise ShapeError(f"{who}: steps must be an integer >= 2, got {steps!r}")
    return int(steps)


def _as_frames(frames, dim: int, who: str) -> dict[str, Frame]:
    if not isinstance(frames, Mapping) or not frames:
        raise ShapeError(f"{who}: frames must be a non-empty mapping {{name: Frame}}")
    out: dict[str, Frame] = {}
    for name, fr in frames.items():
        if not isinstance(fr, Frame):
            raise ShapeError(f"{who}: frames[{name!r}] must be a tpinfer.Frame, got {type(fr).__name__}")
        if fr.dim != dim:
            raise ShapeError(f"{who}: frames[{name!r}] has D = {fr.dim} but the trajectories have D = {dim}")
        out[str(name)] = fr
    return out


@dataclass(eq=False)
class Demonstration:
    """One recorded (or generated) interaction.

    Args:
        human: (T, D) human trajectory (hand, cup centre, spout...) in world
            coordinates, in [m].
        robot: (T, D) robot end-effector trajectory in world coordinates, in [m].
        frames: ``{name: Frame}`` task parameters of this demonstration
            (``"human"``, ``"robot"``, ``"object"``, ...).
        gripper: (T,) robot gripper command in [0, 1] (0 open, 1 closed); zeros
            when omitted.
        duration: real duration of the movement in [s] (None when unknown).
        meta: free-form metadata (position, demo index, events such as
            ``{"events": {"human_grasp": 0.1, "human_release": 0.8}}`` as
            fractions of normalised time...).

    ``human`` and ``robot`` must have the same T and D.
    """

    human: np.ndarray
    robot: np.ndarray
    frames: dict[str, Frame]
    gripper: np.ndarray | None = None
    duration: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        who = f"Demonstration{self._label()}"
        self.human = as_trajectory(self.human, f"{who}.human")
        self.robot = as_trajectory(self.robot, f"{who}.robot")
        if self.human.shape != self.robot.shape:
            raise ShapeError(
                f"{who}: human {self.human.shape} and robot {self.robot.shape} must have the same "
                "(T, D); resample both to the same number of steps"
            )
        self.frames = _as_frames(self.frames, self.dim, who)
        if self.gripper is None:
            self.gripper = np.zeros(self.steps)
        else:
            g = as_float_array(self.gripper, f"{who}.gripper", f"a ({self.steps},) array").reshape(-1)
            if g.shape != (self.steps,):
                raise ShapeError(f"{who}.gripper: expected shape ({self.steps},), got {np.shape(self.gripper)}")
            require_finite(g, f"{who}.gripper")
            if g.min() < 0.0 or g.max() > 1.0:
                raise ShapeError(f"{who}.gripper: values must lie in [0, 1] (0 open, 1 closed)")
            self.gripper = g
        if self.duration is not None:
            try:
                d = float(self.duration)
            except (TypeError, ValueError):
                d = float("nan")
            if not np.isfinite(d) or d <= 0:
                raise ShapeError(f"{who}.duration: must be a positive number of seconds, got {self.duration}")
            self.duration = d
        if self.meta is not None and not isinstance(self.meta, Mapping):
            raise ParameterError(f"{who}.meta: must be a mapping (a dict of metadata) or None, "
                                 f"got {type(self.meta).__name__}")
        self.meta = dict(self.meta or {})

    def _label(self) -> str:
        meta = getattr(self, "meta", None)
        if isinstance(meta, Mapping) and "name" in meta:
            return f"[{meta['name']}]"
        return ""

    @property
    def steps(self) -> int:
        """Number of time steps T."""
        return self.human.shape[0]

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return self.human.shape[1]

    def frame(self, name: str) -> Frame:
        """The frame ``name``, or :class:`UnknownFrameError` listing the ones present."""
        try:
            return self.frames[name]
        except KeyError:
            raise UnknownFrameError(
                f"Demonstration{self._label()}: no frame {name!r}; it has {sorted(self.frames)}"
            ) from None

    def resampled(self, steps: int = DEFAULT_STEPS) -> Demonstration:
        """A copy on ``steps`` time-normalised samples (gripper by nearest sample)."""
        steps = _check_steps(steps, f"Demonstration{self._label()}.resampled")
        if steps == self.steps:
            return self
        # nearest original sample on normalised time (not the next one: searchsorted
        # would shift every switch of the gripper late by up to one sample)
        near = np.rint(np.linspace(0.0, self.steps - 1, steps)).astype(np.intp)
        g = self.gripper[near]
        return Demonstration(
            resample(self.human, steps), resample(self.robot, steps), dict(self.frames),
            g, self.duration, dict(self.meta),
        )


@dataclass(eq=False)
class Prediction:
    """What a method predicts from a human movement.

    Attributes:
        robot: (T, D) predicted robot trajectory in world coordinates, in [m].
        robot_cov: (T, D, D) its covariance per step, in [m^2].
        frames: the frames the method used or inferred, ``{name: Frame}``
            (empty for methods that infer none).
        gripper: (T,) gripper schedule in [0, 1].
        info: method-specific extras (residuals, responsibilities, phase...).
        frame_quality: how well the data determined each inferred frame,
            ``{name: {"sv_ratio", "residual_m", "ambiguous"}}``
            (:func:`tpinfer.procrustes.frame_quality`); empty for methods that infer none.
    """

    robot: np.ndarray
    robot_cov: np.ndarray
    frames: dict[str, Frame] = field(default_factory=dict)
    gripper: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)
    frame_quality: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.robot = as_trajectory(self.robot, "Prediction.robot")
        T, D = self.robot.shape
        self.robot_cov = as_float_array(self.robot_cov, "Prediction.robot_cov", f"a {(T, D, D)} array")
        if self.robot_cov.shape != (T, D, D):
            raise ShapeError(f"Prediction.robot_cov: expected shape {(T, D, D)}, got {self.robot_cov.shape}")
        require_finite(self.robot_cov, "Prediction.robot_cov")
        self.gripper = np.zeros(T) if self.gripper is None else as_float_array(self.gripper, "Prediction.gripper")
        if self.gripper.shape != (T,):
            raise ShapeError(f"Prediction.gripper: expected shape ({T},), got {self.gripper.shape}")
        require_finite(self.gripper, "Prediction.gripper")


def as_demo_list(demos) -> list[Demonstration]:
    """``demos`` as a list (one :class:`Demonstration` becomes a list of one)."""
    if isinstance(demos, Demonstration):
        return [demos]
    if isinstance(demos, Mapping | str | bytes):
        raise ShapeError(f"expected a sequence of tpinfer.Demonstration, got {type(demos).__name__}")
    try:
        return list(demos)
    except TypeError:
        raise ShapeError(
            f"expected a sequence of tpinfer.Demonstration, got {type(demos).__name__}"
        ) from None


def _check_types(demos: list) -> None:
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise ShapeError(f"demonstration {i}: expected a tpinfer.Demonstration, got {type(d).__name__}")


def gripper_schedule(demos: Sequence[Demonstration], threshold: float = 0.5) -> np.ndarray:
    """The gripper schedule of a training set: per-step mean command, thresholded.

    Returns a (T,) array of 0.0 (open) and 1.0 (closed): 1 where the mean of the
    demonstrations' gripper commands is >= ``threshold``. Demonstrations must
    share T (see :func:`check_demonstrations`).
    """
    threshold = fraction(threshold, "threshold", "gripper_schedule")
    demos = as_demo_list(demos)
    if not demos:
        raise InsufficientDataError("gripper_schedule: got no demonstrations")
    _check_types(demos)
    T = demos[0].steps
    for i, d in enumerate(demos):
        if d.steps != T:
            raise ShapeError(f"gripper_schedule: demonstration {i} has {d.steps} steps, demonstration 0 has {T}")
    mean = np.mean([d.gripper for d in demos], axis=0)
    return (mean >= threshold).astype(np.float64)


def check_demonstrations(
    demos: Sequence[Demonstration], *, min_count: int = 2, frames: Sequence[str] = ()
) -> tuple[int, int]:
    """Validate a training set; return its (T, D).

    All demonstrations must be :class:`Demonstration` objects with the same T
    and D, at least ``min_count`` of them, and each must carry the ``frames``
    named.
    """
    min_count = integer(min_count, "min_count", "check_demonstrations", low=0)
    demos = as_demo_list(demos)
    if len(demos) < min_count:
        raise InsufficientDataError(
            f"need at least {min_count} demonstrations to fit, got {len(demos)}"
        )
    _check_types(demos)
    if isinstance(frames, str):
        frames = (frames,)
    T, D = demos[0].steps, demos[0].dim
    for i, d in enumerate(demos):
        if d.dim != D:
            raise ShapeError(f"demonstration {i}{d._label()}: D = {d.dim} but demonstration 0 has D = {D}")
        if d.steps != T:
            raise ShapeError(
                f"demonstration {i}{d._label()}: {d.steps} steps but demonstration 0 has {T}; "
                "resample all to the same length (tpinfer.resample or Demonstration.resampled)"
            )
        for name in frames:
            if name not in d.frames:
                raise UnknownFrameError(
                    f"demonstration {i}{d._label()}: missing frame {name!r} (it has {sorted(d.frames)})"
                )
    return T, D
