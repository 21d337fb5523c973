"""The bound method: one calling convention for every method (built-in or a user's), and its output checked.

Every method is wrapped in a :class:`BoundMethod`: ``fit(train)`` then
``predict(test, known_frames) -> Prediction``. A user method may return a
:class:`tpinfer.Prediction`, any object with ``.robot`` (and optionally
``.gripper``, ``.robot_cov``, ``.frames``, ``.info``), or a bare (T, D) array; a
missing gripper schedule becomes the training mean schedule
(:func:`as_prediction`). A method whose ``fit`` takes ``facts`` is given the
task's :class:`scenarios.tasks.facts.TaskFacts`.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from scenarios.layout.instance import robot_duration
from tpinfer import Demonstration, Frame, Prediction, TPInferError, resample


class MethodOutputError(TPInferError, ValueError):
    """A method's prediction has the wrong type, shape or non-finite values."""


@runtime_checkable
class Method(Protocol):
    """What a method is: ``fit(demos) -> self`` and ``predict(human, known_frames=None) -> Prediction``.

    ``known_frames`` is optional: a user class whose ``predict`` takes only
    ``human`` works unchanged (:class:`BoundMethod` passes the known frames
    only to a ``predict`` that declares them or ``**kwargs``).

    Partial observation (``run/eval --observe F`` < 1): a method that can
    predict from the first part of the human movement declares the class
    attribute ``supports_partial = True`` and takes ``phase`` in ``predict``:
    :meth:`BoundMethod.predict_partial` calls
    ``predict(prefix, [known_frames=...,] phase="auto"[, sample_dt=dt])`` with
    ``prefix`` (n, D) the human movement observed so far, sampled uniformly in
    real time every ``dt`` = 1 / :data:`PARTIAL_RATE_HZ` s (``sample_dt`` only
    when ``predict`` declares it). Its length tells the elapsed time, never the
    fraction: ``"auto"`` means the method estimates its phase itself. It returns
    the *whole* robot movement (T, D) on normalised time (as for a full
    observation) and may put its phase estimate in ``info["phase"]`` and its
    prediction of the whole human movement in ``info["human"]`` (T, D). A method
    without ``supports_partial`` gets a failure record ("method cannot predict
    from a partial observation (observe=0.7)"), never a wrong answer.
    """

    def fit(self, demos: Sequence[Demonstration]) -> Any: ...

    def predict(self, human: np.ndarray, known_frames: Mapping[str, Frame] | None = None) -> Any: ...


#: Rate at which a partial observation is sampled for :meth:`BoundMethod.predict_partial`, in [Hz].
PARTIAL_RATE_HZ = 100.0


class PartialObservationError(TPInferError, ValueError):
    """The method cannot predict from a partial observation (it does not declare ``supports_partial``)."""


def supports_partial(model: Any) -> bool:
    """Whether a model predicts from a partial movement: ``supports_partial is True`` or a ``predict_demo``."""
    return getattr(model, "supports_partial", False) is True or callable(getattr(model, "predict_demo", None))


def _declares(model: Any, name: str, method: str = "predict") -> bool:
    """Whether ``model.<method>`` takes a keyword ``name`` (or ``**kwargs``)."""
    try:
        params = inspect.signature(getattr(model, method)).parameters.values()
    except (TypeError, ValueError, AttributeError):
        return False
    return any(p.name == name or p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


class BoundMethod:
    """A method with the protocol's calling convention.

    ``fit(train)`` fits the wrapped model on the training demonstrations;
    ``predict(test, known_frames)`` hands it the test demonstration's human
    trajectory (and the known frames when its ``predict`` declares them, see
    :class:`Method`) and returns a validated :class:`tpinfer.Prediction` on the
    test's T steps. A model with ``predict_demo(test)`` (the :class:`Oracle`)
    is given the whole test demonstration instead.
    """

    def __init__(self, name: str, model: Any, *, true_frames: bool = False, facts: Any = None,
                 params: Mapping[str, Any] | None = None) -> None:
        """Args:
            name: the method's canonical spec (``str(MethodSpec)``), as records name it.
            model: the unfitted estimator.
            true_frames: a ceiling: it is given every true frame of the test demonstration.
            facts: the task's :class:`scenarios.tasks.facts.TaskFacts`, given to a ``fit`` that takes ``facts``.
            params: the estimator's resolved parameters (records carry them as ``method_params``).
        """
        self.name = name
        self.model = model
        self.true_frames = bool(true_frames)
        self.facts = facts
        self.params = dict(params or {})
        self.takes_known_frames = accepts_known_frames(model)
        self.supports_partial = supports_partial(model)
        self._fit_takes_facts = _declares(model, "facts", "fit")
        self._train: list[Demonstration] = []

    def fit(self, train: Sequence[Demonstration]) -> BoundMethod:
        """Fit the model on copies of the training demonstrations (what it does to them stays its own)."""
        self._train = list(train)
        mine = copy.deepcopy(self._train)
        if self._fit_takes_facts:
            self.model.fit(mine, facts=self.facts)
        else:
            self.model.fit(mine)
        return self

    def predict(self, test: Demonstration, known_frames: Mapping[str, Frame] | None = None) -> Prediction:
        """The model's prediction from a copy of the test's human movement (and of the known frames)."""
        if callable(getattr(self.model, "predict_demo", None)):
            out: Any = self.model.predict_demo(copy.deepcopy(test))
        elif self.takes_known_frames:
            out = self.model.predict(test.human.copy(), known_frames=_copied(known_frames))
        else:
            out = self.model.predict(test.human.copy())
        return as_prediction(out, self._train, test.steps, who=self.name, dim=test.dim)

    def predict_partial(self, test: Demonstration, prefix: np.ndarray, known_frames: Mapping[str, Frame] | None = None,
                        *, observe: float) -> Prediction:
        """Predict the whole robot movement from ``prefix``, the first part of ``test``'s human movement.

        ``prefix`` (n, D) is sampled every 1 / :data:`PARTIAL_RATE_HZ` s; ``observe``
        only names the episode in the error. The :class:`Oracle` (``predict_demo``)
        returns the demonstration's own movement, as for a full observation.

        Raises:
            PartialObservationError: the model does not declare ``supports_partial`` (:class:`Method`).
        """
        if not self.supports_partial:
            raise PartialObservationError(f"method cannot predict from a partial observation (observe={observe:g})")
        if callable(getattr(self.model, "predict_demo", None)):
            return self.predict(test, known_frames)
        kwargs: dict[str, Any] = {"phase": "auto"}
        if self.takes_known_frames:
            kwargs["known_frames"] = _copied(known_frames)
        if _declares(self.model, "sample_dt"):
            kwargs["sample_dt"] = 1.0 / PARTIAL_RATE_HZ
        out = self.model.predict(np.array(prefix, dtype=np.float64), **kwargs)
        return as_prediction(out, self._train, test.steps, who=self.name, dim=test.dim)


def _copied(frames: Mapping[str, Frame] | None) -> dict[str, Frame]:
    """Copies of the known frames (a method that changes one changes its own)."""
    return {name: Frame(f.A.copy(), f.b.copy()) for name, f in (frames or {}).items()}


class Oracle:
    """The test demonstration's own robot trajectory and gripper schedule (ignores the training set)."""

    def fit(self, demos: Sequence[Demonstration]) -> Oracle:  # noqa: ARG002
        return self

    def predict_demo(self, test: Demonstration) -> Prediction:
        """The demonstration's own robot movement, gripper schedule and timing (``info["robot_duration_s"]``)."""
        T, D = test.robot.shape
        return Prediction(test.robot.copy(), np.zeros((T, D, D)), dict(test.frames), test.gripper.copy(),
                          info={"robot_duration_s": robot_duration(test)})


def mean_gripper(train: Sequence[Demonstration], steps: int) -> np.ndarray:
    """The mean gripper schedule of the training set on ``steps`` steps, thresholded at 0.5."""
    if not train:
        return np.zeros(steps)
    g = np.mean([resample(d.gripper, steps) for d in train], axis=0)
    return (g >= 0.5).astype(np.float64)


def as_prediction(out: Any, train: Sequence[Demonstration], steps: int, *, who: str = "method",
                  dim: int | None = None) -> Prediction:
    """Turn what a method returned into a :class:`tpinfer.Prediction` of ``steps`` steps.

    Accepts a Prediction, an object with ``.robot`` (optionally ``.gripper``,
    ``.robot_cov``, ``.frames``, ``.info``) or a (T, D) array. A trajectory on another
    number of steps is resampled to ``steps``; a missing gripper becomes
    :func:`mean_gripper` of the training set.

    Raises:
        MethodOutputError: not one of those, a trajectory that is not real numbers, of another dimension
            than ``dim`` (the demonstrations'), with NaN or inf, or a gripper command outside [0, 1].
    """
    if hasattr(out, "robot"):
        robot, gripper = out.robot, getattr(out, "gripper", None)
        cov, frames = getattr(out, "robot_cov", None), getattr(out, "frames", None) or {}
        info = getattr(out, "info", None) or {}
    elif isinstance(out, np.ndarray | list | tuple):
        robot, gripper, cov, frames, info = out, None, None, {}, {}
    else:
        raise MethodOutputError(
            f"{who}: predict returned {type(out).__name__}; return a tpinfer.Prediction, "
            "an object with .robot (T, 3) and .gripper (T,), or a (T, 3) array"
        )
    robot = _real(robot, f"{who}: predicted robot trajectory")
    if robot.ndim != 2 or robot.shape[0] < 2 or robot.shape[1] not in (2, 3):
        raise MethodOutputError(f"{who}: predicted robot trajectory must be (T, D), got shape {robot.shape}")
    if dim is not None and robot.shape[1] != dim:
        raise MethodOutputError(f"{who}: predicted robot trajectory is (T, {robot.shape[1]}) but the demonstrations "
                                f"are {dim}-D; return (T, {dim}) points")
    if not np.all(np.isfinite(robot)):
        raise MethodOutputError(f"{who}: predicted robot trajectory holds NaN or inf")
    T, D = robot.shape
    if T != steps:
        robot = resample(robot, steps)
        cov = None
        if gripper is not None:
            gripper = resample(np.asarray(gripper, dtype=np.float64).reshape(-1), steps)
    gripper = mean_gripper(train, steps) if gripper is None else _real(gripper, f"{who}: predicted gripper").reshape(-1)
    if gripper.shape != (steps,):
        raise MethodOutputError(f"{who}: predicted gripper must have shape ({steps},), got {gripper.shape}")
    if not np.all(np.isfinite(gripper)) or gripper.min() < -GRIPPER_TOL or gripper.max() > 1.0 + GRIPPER_TOL:
        raise MethodOutputError(f"{who}: predicted gripper commands must lie in [0, 1] (0 open, 1 closed), got "
                                f"{float(np.nanmin(gripper)):g}..{float(np.nanmax(gripper)):g}")
    gripper = np.clip(gripper, 0.0, 1.0)
    if cov is None or np.shape(cov) != (steps, D, D):
        cov = np.zeros((steps, D, D))
    try:
        return Prediction(robot, np.asarray(cov, dtype=np.float64), dict(frames), gripper,
                          info=dict(info) if isinstance(info, Mapping) else {},
                          frame_quality=getattr(out, "frame_quality", None) or {})
    except TPInferError as exc:
        raise MethodOutputError(f"{who}: invalid prediction ({exc})") from exc


#: Rounding a gripper command may carry beyond [0, 1] and still count as in range.
GRIPPER_TOL = 1e-9


def _real(values: Any, what: str) -> np.ndarray:
    """``values`` as a float64 array, or :class:`MethodOutputError` for complex or non-numeric values."""
    if np.iscomplexobj(values):
        raise MethodOutputError(f"{what} holds complex numbers; return real [m] values")
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MethodOutputError(f"{what} is not numeric ({exc})") from exc


def accepts_known_frames(model: Any) -> bool:
    """Whether ``model.predict`` declares ``known_frames`` (or ``**kwargs``): decided once, when bound."""
    return _declares(model, "known_frames")


