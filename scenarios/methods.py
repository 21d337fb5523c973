"""The method registry: a method name (or ``module:Class``) -> a fitted predictor.

Built-in names (DESIGN.md "Command line"):

- ``tp``: the thesis' TP-inference (:class:`tpinfer.TPInference`, thesis settings: rigid 3-D
  Procrustes, λ = 1e-3 m²),
- ``tp-planar``: the same with the frames' rotations restricted to yaw (the table tasks'
  cups do not tilt, ``planar_axis="z"``) and λ = 1e-5 m² (a 3 mm standard-deviation
  floor instead of 3.2 cm, for data in metres),
- ``promp``: the interaction ProMP benchmark (:class:`tpinfer.InteractionProMP`),
- ``dmp``: the DMP interaction primitive (:class:`tpinfer.DMPInteractionPrimitive`),
- ``mean``: the training mean, no inference (:class:`tpinfer.MeanTrajectory`),
- ``oracle``: the test demonstration's own robot trajectory and gripper (it
  ignores the training set: an upper bound of what the robot can do),
- ``module:Class`` or ``path/to/file.py:Class``: a user's method, anything with ``fit(demos)`` and
  ``predict(human)`` (or ``predict(human, known_frames=...)``); see
  ``examples/my_method.py``.

Every method is wrapped in a :class:`BoundMethod` with one calling
convention: ``fit(train)`` then ``predict(test, known_frames) -> Prediction``.
A user method may return a :class:`tpinfer.Prediction`, any object with
``.robot`` (and optionally ``.gripper``, ``.robot_cov``, ``.frames``), or a
bare (T, D) array; a missing gripper schedule becomes the training mean
schedule.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from tpinfer import Demonstration, Frame, Prediction, TPInferError, resample

#: Built-in method names, in the order the CLI lists them.
BUILTIN_METHODS: tuple[str, ...] = ("tp", "tp-planar", "promp", "mean", "oracle", "dmp")

#: Where each inference method lives (module, class).
_CLASSES: dict[str, tuple[str, str]] = {
    "tp": ("tpinfer", "TPInference"),
    "tp-planar": ("tpinfer", "TPInference"),
    "promp": ("tpinfer", "InteractionProMP"),
    "mean": ("tpinfer", "MeanTrajectory"),
    "dmp": ("tpinfer", "DMPInteractionPrimitive"),
}


#: Fixed constructor keywords of built-in variants (a task's ``method_options`` may override them).
_PRESETS: dict[str, dict[str, Any]] = {
    "tp-planar": {"planar_axis": "z", "reg": 1e-5},
}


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
    if spec in BUILTIN_METHODS:
        if spec in _CLASSES:
            _builtin_class(spec)
        return spec
    if ":" in spec:
        _user_class(spec)
        return spec
    raise UnknownMethodError(
        f"unknown method {spec!r}; choose one of {', '.join(BUILTIN_METHODS)} "
        "or give your own as module:Class (see examples/my_method.py)"
    )


def make_method(spec: str, task: Any = None, seed: int | None = None) -> BoundMethod:
    """A new, unfitted :class:`BoundMethod` for ``spec``.

    Args:
        spec: a built-in name or ``module:Class``.
        task: the :class:`scenarios.tasks.base.Task` the method is used on;
            its ``method_options(name) -> dict`` hook (if it has one) and its
            ``human_frames`` / ``robot_frames`` configure the built-in methods.
        seed: passed as ``random_state`` to a built-in method that takes one
            (the ProMP mixture's initialisation), so fits are reproducible.
    """
    spec = check_method(spec)
    if spec == "oracle":
        return BoundMethod(spec, _Oracle())
    if spec in _CLASSES:
        cls = _builtin_class(spec)
        return BoundMethod(spec, cls(**_options(cls, spec, task, seed)))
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


class BoundMethod:
    """A method with the protocol's calling convention.

    ``fit(train)`` fits the wrapped model on the training demonstrations;
    ``predict(test, known_frames)`` hands it the test demonstration's human
    trajectory (and the known frames when its ``predict`` accepts them) and
    returns a validated :class:`tpinfer.Prediction` on the test's T steps.
    """

    def __init__(self, name: str, model: Any) -> None:
        self.name = name
        self.model = model
        self._train: list[Demonstration] = []

    def fit(self, train: Sequence[Demonstration]) -> BoundMethod:
        self._train = list(train)
        self.model.fit(self._train)
        return self

    def predict(self, test: Demonstration, known_frames: Mapping[str, Frame] | None = None) -> Prediction:
        if isinstance(self.model, _Oracle):
            out: Any = self.model.predict_demo(test)
        elif _accepts_known_frames(self.model.predict):
            out = self.model.predict(test.human, known_frames=dict(known_frames or {}))
        else:
            out = self.model.predict(test.human)
        return as_prediction(out, self._train, test.steps, who=self.name)


class _Oracle:
    """The test demonstration's own robot trajectory and gripper schedule."""

    def fit(self, demos: Sequence[Demonstration]) -> _Oracle:  # noqa: ARG002  (ignores training)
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


def _accepts_known_frames(fn: Any) -> bool:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == "known_frames" or p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def _builtin_class(name: str) -> type:
    mod_name, cls_name = _CLASSES[name]
    mod = importlib.import_module(mod_name)
    cls = getattr(mod, cls_name, None)
    if cls is None:
        raise MethodImportError(f"method {name!r}: {mod_name}.{cls_name} is not available in this installation")
    return cls


def _user_class(spec: str) -> type:
    mod_name, _, cls_name = spec.rpartition(":")
    if not mod_name or not cls_name:
        raise MethodImportError(
            f"method {spec!r}: write a user method as module:Class or path/to/file.py:Class, "
            "e.g. examples/my_method.py:NearestDemo"
        )
    try:
        mod = _import_user_module(mod_name)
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


def _import_user_module(mod_name: str) -> ModuleType:
    """Import a module by dotted name (the working folder on the path, as ``python -m`` does) or file path."""
    if mod_name.endswith(".py") or os.sep in mod_name or "/" in mod_name:
        path = Path(mod_name).resolve()
        if not path.is_file():
            raise MethodImportError(f"method file {mod_name!r} does not exist")
        name = "tpinfer_user_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise MethodImportError(f"method file {mod_name!r} cannot be loaded as Python")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[name]
            raise
        return mod
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)
    return importlib.import_module(mod_name)


def _options(cls: type, name: str, task: Any, seed: int | None = None) -> dict[str, Any]:
    """Constructor keywords for a built-in method on ``task`` (only those ``cls`` accepts)."""
    hook = getattr(task, "method_options", None)
    opts: dict[str, Any] = dict(_PRESETS.get(name, {}))
    opts.update(dict(hook(name) or {}) if callable(hook) else {})
    try:
        params = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return opts
    for key in ("human_frames", "robot_frames"):
        if key in params and key not in opts and hasattr(task, key):
            opts[key] = tuple(getattr(task, key))
    if seed is not None and "random_state" in params and "random_state" not in opts:
        opts["random_state"] = int(seed) % 2**32
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        opts = {k: v for k, v in opts.items() if k in params}
    return opts
