"""The method registry: a method name (or ``module:Class``) -> a fitted predictor.

A built-in method is one :func:`register_method` call below: its factory
(the model for a task and an episode seed), its help line (the CLI help lists
it) and its report colour and order (the plots read it). Built-in names
(DESIGN.md "Command line") are listed by :func:`method_names`; ``tpinfer-sim
run --help`` prints each with its help line.

``module:Class`` or ``path/to/file.py:Class`` is a user's method: anything
with ``fit(demos)`` and ``predict(human)`` or ``predict(human, known_frames=None)``
(the :class:`Method` protocol; see ``examples/my_method.py``).

Every method is wrapped in a :class:`BoundMethod` with one calling
convention: ``fit(train)`` then ``predict(test, known_frames) -> Prediction``.
A user method may return a :class:`tpinfer.Prediction`, any object with
``.robot`` (and optionally ``.gripper``, ``.robot_cov``, ``.frames``), or a
bare (T, D) array; a missing gripper schedule becomes the training mean
schedule.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from scenarios.plugins import import_user_module
from tpinfer import Demonstration, Frame, Prediction, TPInferError, resample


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


#: A factory of a built-in method: (task or None, episode seed or None) -> an unfitted model.
MethodFactory = Callable[[Any, "int | None"], Any]


@dataclass(frozen=True)
class MethodEntry:
    """One built-in method.

    Attributes:
        name: the CLI name.
        factory: ``factory(task, seed)`` -> an unfitted model with ``fit`` / ``predict``.
        help: one line for the CLI help and the report.
        color: matplotlib colour of the method in the report's plots.
        learns: drawn in the model and jerk plots (it learns a model; the oracle does not).
        true_frames: the protocol gives it every true frame of the test demonstration at prediction
            time (a ceiling: the method's retrieval with perfectly inferred task parameters).
    """

    name: str
    factory: MethodFactory
    help: str
    color: str
    learns: bool = True
    true_frames: bool = False


#: The built-in methods in display order (registration order).
REGISTRY: dict[str, MethodEntry] = {}


def register_method(name: str, factory: MethodFactory, *, help: str, color: str,  # noqa: A002
                    learns: bool = True, true_frames: bool = False) -> MethodEntry:
    """Register a built-in method (one call per method; the CLI help and the reports read it)."""
    if not name or ":" in name:
        raise TPInferError(f"method name {name!r}: give a non-empty name without ':'")
    entry = MethodEntry(name, factory, help, color, learns, true_frames)
    REGISTRY[name] = entry
    return entry


def method_entry(name: str) -> MethodEntry | None:
    """The registry entry of a built-in method, or None for a user method."""
    return REGISTRY.get(name)


def method_help() -> str:
    """``name: help`` of every built-in method, for the CLI help."""
    return "; ".join(f"{e.name}: {e.help}" for e in REGISTRY.values())


def _task_frames(task: Any) -> dict[str, tuple[str, ...]]:
    """The human / robot frame names of ``task`` (TP models' ``human_frames`` / ``robot_frames``)."""
    return {k: tuple(getattr(task, k)) for k in ("human_frames", "robot_frames") if hasattr(task, k)}


def _task_options(task: Any, name: str) -> dict[str, Any]:
    """A task's ``method_options(name)`` hook: constructor keywords for a built-in method on it."""
    hook = getattr(task, "method_options", None)
    return dict(hook(name) or {}) if callable(hook) else {}


def _tp(name: str, cls: str = "TPInference", options_of: str | None = None, **preset: Any) -> MethodFactory:
    """A TP method's factory: the task's frames, ``preset`` and the task's options for ``name`` (or for
    ``options_of``: a variant takes the options of the method it varies)."""
    def factory(task: Any, seed: int | None) -> Any:  # noqa: ARG001  (deterministic)
        import tpinfer

        return getattr(tpinfer, cls)(**{**_task_frames(task), **preset, **_task_options(task, options_of or name)})
    return factory


def _promp(task: Any, seed: int | None) -> Any:
    from tpinfer import InteractionProMP

    rs = None if seed is None else int(seed) % 2**32
    return InteractionProMP(**{"random_state": rs, **_task_options(task, "promp")})


def _promp_mixture(task: Any, seed: int | None) -> Any:
    from tpinfer import MixtureInteractionProMP

    rs = None if seed is None else int(seed) % 2**32
    return MixtureInteractionProMP(**{"random_state": rs, **_task_options(task, "promp-mixture")})


def _tp_gmm(task: Any, seed: int | None) -> Any:
    from tpinfer import TPGMM

    rs = None if seed is None else int(seed) % 2**32
    return TPGMM(**{**_task_frames(task), "planar_axis": "z", "random_state": rs, **_task_options(task, "tp-gmm")})


def _plain(cls_name: str, name: str) -> MethodFactory:
    def factory(task: Any, seed: int | None) -> Any:  # noqa: ARG001
        import tpinfer

        return getattr(tpinfer, cls_name)(**_task_options(task, name))
    return factory


register_method("tp", _tp("tp"), color="tab:blue",
                help="the thesis' TP-inference (rigid 3-D Procrustes, lambda = 1e-3 m^2)")
register_method("tp-planar", _tp("tp-planar", planar_axis="z", reg="auto"), color="tab:cyan",
                help="TP-inference with yaw-only frames and lambda chosen in fit by leave-one-out on the "
                     "training demonstrations (lambda = c * mean local variance, c in 1e-4..1)")
register_method("tp-gmm", _tp_gmm, color="tab:pink",
                help="TP-GMM + GMR (Calinon 2016) with yaw-only frames, K chosen in fit by leave-one-"
                     "demonstration-out likelihood")
register_method("tp-em", _tp("tp-em", cls="TPInferenceEM", planar_axis="z", reg="auto"), color="tab:brown",
                help="TP-inference with EM re-weighting and DTW time alignment (thesis 7.1); yaw-only frames, "
                     "lambda chosen in fit by leave-one-out")
register_method("tp-ml", _tp("tp-ml", cls="TPInferenceEM", planar_axis="z", reg="auto", frame_fit="likelihood"),
                color="tab:red",
                help="tp-em's DTW time alignment, then the frames of maximum likelihood under the human model's "
                     "product of Gaussians (all steps, a global yaw search, priors from the training frames) "
                     "instead of the thesis' match; yaw-only frames, lambda chosen in fit by leave-one-out")
register_method("tp-auto", _tp("tp-auto", cls="TPInferenceEM", planar_axis="z", reg="auto", frame_fit="auto",
                                reg_score="frames"),
                color="navy", help="tp-em's DTW time alignment, then the frame estimator (tp-em's match or "
                "tp-ml's likelihood) and lambda chosen together in fit by leave-one-out on the training "
                "demonstrations, each fold scored by its frame inference (the robot retrieval against the one "
                "under the held-out true frames; one-standard-error rule, the match first); a task may hold a "
                "round object's yaw (Cuppile's cup); yaw-only frames")
register_method("tp-auto-rec", _tp("tp-auto-rec", cls="TPInferenceEM", options_of="tp-auto", planar_axis="z",
                                    reg="auto", frame_fit="auto", reg_score="frames", unseen_relations="reconcile"),
                color="darkorange", help="tp-auto, and where two of the robot model's frames stand as no training "
                "demonstration had them, the pair reconciled step by step: the frame at least as sure in every "
                "direction takes the other along through the training relation (tpinfer.reconcile); elsewhere "
                "tp-auto's prediction exactly")
register_method("tp-planar-true", _tp("tp-planar-true", planar_axis="z", reg="auto"), color="tab:gray",
                true_frames=True,
                help="a ceiling, not a method: tp-planar given the test demonstration's true task frames "
                     "(its retrieval with perfectly inferred task parameters)")
register_method("promp", _promp, color="tab:green",
                help="interaction ProMP, one Gaussian (Maeda 2014, eq 4.2); see promp-mixture for the thesis' mixture")
register_method("promp-mixture", _promp_mixture, color="tab:olive",
                help="the thesis' benchmark: Ewerton 2015's mixture of interaction ProMPs, K in 1..3 chosen in fit "
                     "by leave-one-out prediction error on the training demonstrations (one-standard-error rule)")
register_method("dmp", _plain("DMPInteractionPrimitive", "dmp"), color="tab:purple",
                help="DMP interaction primitive (eq 2.13-2.21)")
register_method("mean", _plain("MeanTrajectory", "mean"), color="black",
                help="the training mean, no inference")
register_method("oracle", lambda task, seed: Oracle(), color="tab:orange", learns=False,
                help="the test demonstration's own robot movement (upper bound)")

#: Built-in method names, in the order the CLI lists them (derived from :data:`REGISTRY`).
BUILTIN_METHODS: tuple[str, ...] = tuple(REGISTRY)


class UnknownMethodError(TPInferError, KeyError):
    """The method name is neither built in nor a ``module:Class`` reference."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


class MethodImportError(TPInferError, ImportError):
    """A ``module:Class`` method cannot be imported, is missing, or lacks fit/predict."""


class MethodOutputError(TPInferError, ValueError):
    """A method's prediction has the wrong type, shape or non-finite values."""


def method_names() -> list[str]:
    """The built-in method names."""
    return list(BUILTIN_METHODS)


def check_method(spec: str) -> str:
    """Validate a method spec without fitting anything; return it stripped.

    Raises :class:`UnknownMethodError` or :class:`MethodImportError` with a
    message saying what to fix.
    """
    spec = str(spec).strip()
    if spec in REGISTRY:
        return spec
    if ":" in spec:
        _user_class(spec)
        return spec
    raise UnknownMethodError(
        f"unknown method {spec!r}; choose one of {', '.join(REGISTRY)} "
        "or give your own as module:Class (see examples/my_method.py)"
    )


def make_method(spec: str, task: Any = None, seed: int | None = None) -> BoundMethod:
    """A new, unfitted :class:`BoundMethod` for ``spec``.

    Args:
        spec: a built-in name or ``module:Class``.
        task: the :class:`scenarios.tasks.base.Task` the method is used on;
            its ``human_frames`` / ``robot_frames`` and its optional
            ``method_options(name) -> dict`` hook configure the built-in methods.
        seed: the episode seed; a built-in method with random draws (the
            ProMP mixture's initialisation) takes its ``random_state`` from it.
    """
    spec = check_method(spec)
    entry = REGISTRY.get(spec)
    if entry is not None:
        return BoundMethod(spec, entry.factory(task, seed), true_frames=entry.true_frames)
    cls = _user_class(spec)
    try:
        model = cls()
    except TPInferError:
        raise
    except Exception as exc:
        raise MethodImportError(
            f"method {spec!r}: {cls.__name__}() failed ({type(exc).__name__}: {exc}); "
            "a user method must be constructible without arguments"
        ) from exc
    return BoundMethod(spec, model)


#: Rate at which a partial observation is sampled for :meth:`BoundMethod.predict_partial`, in [Hz].
PARTIAL_RATE_HZ = 100.0


class PartialObservationError(TPInferError, ValueError):
    """The method cannot predict from a partial observation (it does not declare ``supports_partial``)."""


def supports_partial(model: Any) -> bool:
    """Whether a model predicts from a partial movement: ``supports_partial is True`` or a ``predict_demo``."""
    return getattr(model, "supports_partial", False) is True or callable(getattr(model, "predict_demo", None))


def _declares(model: Any, name: str) -> bool:
    try:
        params = inspect.signature(model.predict).parameters.values()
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

    def __init__(self, name: str, model: Any, *, true_frames: bool = False) -> None:
        self.name = name
        self.model = model
        self.true_frames = bool(true_frames)
        self.takes_known_frames = accepts_known_frames(model)
        self.supports_partial = supports_partial(model)
        self._train: list[Demonstration] = []

    def fit(self, train: Sequence[Demonstration]) -> BoundMethod:
        self._train = list(train)
        self.model.fit(self._train)
        return self

    def predict(self, test: Demonstration, known_frames: Mapping[str, Frame] | None = None) -> Prediction:
        if callable(getattr(self.model, "predict_demo", None)):
            out: Any = self.model.predict_demo(test)
        elif self.takes_known_frames:
            out = self.model.predict(test.human, known_frames=dict(known_frames or {}))
        else:
            out = self.model.predict(test.human)
        return as_prediction(out, self._train, test.steps, who=self.name)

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
            kwargs["known_frames"] = dict(known_frames or {})
        if _declares(self.model, "sample_dt"):
            kwargs["sample_dt"] = 1.0 / PARTIAL_RATE_HZ
        out = self.model.predict(np.asarray(prefix, dtype=np.float64), **kwargs)
        return as_prediction(out, self._train, test.steps, who=self.name)


class Oracle:
    """The test demonstration's own robot trajectory and gripper schedule (ignores the training set)."""

    def fit(self, demos: Sequence[Demonstration]) -> Oracle:  # noqa: ARG002
        return self

    def predict_demo(self, test: Demonstration) -> Prediction:
        T, D = test.robot.shape
        return Prediction(test.robot.copy(), np.zeros((T, D, D)), dict(test.frames), test.gripper.copy())


def mean_gripper(train: Sequence[Demonstration], steps: int) -> np.ndarray:
    """The mean gripper schedule of the training set on ``steps`` steps, thresholded at 0.5."""
    if not train:
        return np.zeros(steps)
    g = np.mean([resample(d.gripper, steps) for d in train], axis=0)
    return (g >= 0.5).astype(np.float64)


def as_prediction(out: Any, train: Sequence[Demonstration], steps: int, *, who: str = "method") -> Prediction:
    """Turn what a method returned into a :class:`tpinfer.Prediction` of ``steps`` steps.

    Accepts a Prediction, an object with ``.robot`` (optionally ``.gripper``,
    ``.robot_cov``, ``.frames``) or a (T, D) array. A trajectory on another
    number of steps is resampled to ``steps``; a missing gripper becomes
    :func:`mean_gripper` of the training set.
    """
    if isinstance(out, Prediction) and out.robot.shape[0] == steps:
        return out
    if hasattr(out, "robot"):
        robot, gripper = out.robot, getattr(out, "gripper", None)
        cov, frames = getattr(out, "robot_cov", None), getattr(out, "frames", None) or {}
    elif isinstance(out, np.ndarray | list | tuple):
        robot, gripper, cov, frames = out, None, None, {}
    else:
        raise MethodOutputError(
            f"{who}: predict returned {type(out).__name__}; return a tpinfer.Prediction, "
            "an object with .robot (T, 3) and .gripper (T,), or a (T, 3) array"
        )
    try:
        robot = np.asarray(robot, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MethodOutputError(f"{who}: predicted robot trajectory is not numeric ({exc})") from exc
    if robot.ndim != 2 or robot.shape[0] < 2 or robot.shape[1] not in (2, 3):
        raise MethodOutputError(f"{who}: predicted robot trajectory must be (T, D), got shape {robot.shape}")
    if not np.all(np.isfinite(robot)):
        raise MethodOutputError(f"{who}: predicted robot trajectory holds NaN or inf")
    T, D = robot.shape
    if T != steps:
        robot = resample(robot, steps)
        cov = None
        if gripper is not None:
            gripper = resample(np.asarray(gripper, dtype=np.float64).reshape(-1), steps)
    if gripper is None:
        gripper = mean_gripper(train, steps)
    gripper = np.clip(np.asarray(gripper, dtype=np.float64).reshape(-1), 0.0, 1.0)
    if gripper.shape != (steps,):
        raise MethodOutputError(f"{who}: predicted gripper must have shape ({steps},), got {gripper.shape}")
    if cov is None or np.shape(cov) != (steps, D, D):
        cov = np.zeros((steps, D, D))
    try:
        return Prediction(robot, np.asarray(cov, dtype=np.float64), dict(frames), gripper)
    except TPInferError as exc:
        raise MethodOutputError(f"{who}: invalid prediction ({exc})") from exc


def accepts_known_frames(model: Any) -> bool:
    """Whether ``model.predict`` declares ``known_frames`` (or ``**kwargs``): decided once, when bound."""
    try:
        params = inspect.signature(model.predict).parameters.values()
    except (TypeError, ValueError, AttributeError):
        return False
    return any(p.name == "known_frames" or p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def _user_class(spec: str) -> type:
    mod_name, _, cls_name = spec.rpartition(":")
    if not mod_name or not cls_name:
        raise MethodImportError(
            f"method {spec!r}: write a user method as module:Class or path/to/file.py:Class, "
            "e.g. examples/my_method.py:NearestDemo"
        )
    try:
        mod = import_user_module(mod_name, MethodImportError, what="method")
    except MethodImportError:
        raise
    except ImportError as exc:
        raise MethodImportError(
            f"method {spec!r}: cannot import module {mod_name!r} ({exc}); "
            "check the name and that its folder is on PYTHONPATH (or give path/to/file.py:Class)"
        ) from exc
    except Exception as exc:
        raise MethodImportError(
            f"method {spec!r}: importing {mod_name!r} raised {type(exc).__name__}: {exc}"
        ) from exc
    obj: Any = mod
    for part in cls_name.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise MethodImportError(f"method {spec!r}: module {mod_name!r} has no attribute {cls_name!r}")
    if not inspect.isclass(obj):
        raise MethodImportError(f"method {spec!r}: {cls_name!r} is not a class")
    missing = [m for m in ("fit", "predict") if not callable(getattr(obj, m, None))]
    if missing:
        raise MethodImportError(f"method {spec!r}: class {cls_name!r} lacks {' and '.join(missing)}; "
                                "a method needs fit(demos) and predict(human)")
    return obj
