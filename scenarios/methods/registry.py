"""The method registry: task-independent presets of the estimators, and the one way to make a method.

A built-in method is a *preset*: one estimator class with fixed keyword
arguments, the same on every task, in one of three groups (:data:`GROUPS`):

* ``method``: the task-parameterized methods this testbed is about;
* ``baseline``: the benchmarks from the literature and the no-inference mean;
* ``ceiling``: not methods, upper bounds (the demonstration's own movement, a
  method given the true task frames).

One preset is marked recommended (:data:`RECOMMENDED`): the CLI's default and
the README's quick start. A user's method is ``module:Class`` or
``path/file.py:Class``; both take keyword arguments in a spec
(:mod:`scenarios.methods.spec`): ``tp-auto(frame_fit='match')``,
``examples/my_method.py:NearestDemo(k=3)``.

:func:`make_method` builds one for a task: the task's facts
(:class:`scenarios.tasks.facts.TaskFacts`) set what a frame-based estimator
reads of them (:func:`fact_params`, the same rule on every task), then the
preset's keywords, then the spec's, which win. Every preset's estimator has
``get_params`` (the scikit-learn contract), so a record carries the resolved
parameters (``method_params``).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from scenarios.methods.bound import BoundMethod
from scenarios.methods.spec import MethodSpec, MethodSpecError
from scenarios.plugins import import_user_module
from scenarios.tasks.facts import TaskFacts
from tpinfer import ParameterError, TPInferError

#: The groups of presets, in the order the CLI lists them.
GROUPS: tuple[str, ...] = ("method", "baseline", "ceiling")


@dataclass(frozen=True)
class Preset:
    """One built-in method: an estimator class with fixed keyword arguments.

    Attributes:
        name: the CLI name.
        estimator: ``"module:Class"`` of the estimator (imported when first made).
        params: the preset's keyword arguments (over the class defaults; a spec's override them).
        group: one of :data:`GROUPS`.
        help: one line for ``tpinfer-sim methods`` and the reports.
        color: matplotlib colour of the method in the report's plots.
        true_frames: a ceiling given every true frame of the test demonstration at prediction time.
        recommended: the recommended method (exactly one preset).
    """

    name: str
    estimator: str
    params: Mapping[str, Any] = field(default_factory=dict)
    group: str = "method"
    help: str = ""
    color: str = "gray"
    true_frames: bool = False
    recommended: bool = False

    @property
    def learns(self) -> bool:
        """Whether it learns a model from the training demonstrations (drawn in the model plots)."""
        return self.group != "ceiling" or self.true_frames

    def estimator_class(self) -> type:
        """The estimator class."""
        mod, _, cls = self.estimator.partition(":")
        return getattr(importlib.import_module(mod), cls)


#: The built-in presets in display order (registration order).
REGISTRY: dict[str, Preset] = {}


def register_method(name: str, estimator: str, params: Mapping[str, Any] | None = None, *, group: str = "method",
                    help: str = "", color: str = "gray", true_frames: bool = False,  # noqa: A002
                    recommended: bool = False) -> Preset:
    """Register a built-in preset (one call a method; the CLI, ``methods`` and the reports read it)."""
    if not name or ":" in name or "(" in name:
        raise TPInferError(f"method name {name!r}: give a non-empty name without ':' or '('")
    if group not in GROUPS:
        raise TPInferError(f"method {name!r}: group must be one of {', '.join(GROUPS)}, got {group!r}")
    preset = Preset(name, estimator, dict(params or {}), group, help, color, true_frames, recommended)
    REGISTRY[name] = preset
    return preset


_TP = "tpinfer:TPInference"
_TP_EM = "tpinfer:TPInferenceEM"
#: Yaw-only frames, λ chosen in fit; a yaw-symmetric object's yaw held or inferred as the training demonstrations
#: show better (TPInference(held_yaw_choice="auto"): Drink's cup is better inferred, 0.9 against 8.6 mm median at
#: the task point, Cuppile's better held, 0.5 against 1.9 mm; development seeds 0-1, Test 2, no physics).
_PLANAR_AUTO = {"planar_axis": "z", "reg": "auto", "held_yaw_choice": "auto"}
#: tp-auto's choices by leave-one-out frame scores (at most 12 folds), the robot's movements aligned at their gripper
#: events (tpinfer.event_align: on drawn layouts the grasp otherwise closes 7 cm above the cup, Cuppile, seed 102).
_AUTO = {**_PLANAR_AUTO, "frame_fit": "auto", "reg_score": "frames", "loo_folds": 12, "align_robot": "gripper"}

register_method("tp-auto-rec", _TP_EM, {**_AUTO, "unseen_relations": "reconcile"}, recommended=True,
                color="darkorange", help="tp-auto, with frame pairs that training never showed reconciled step by step")
register_method("tp-auto", _TP_EM, _AUTO, color="navy",
                help="DTW alignment; frame estimator and lambda chosen together in fit by leave-one-out")
register_method("tp-em", _TP_EM, _PLANAR_AUTO, color="tab:brown",
                help="TP-inference with EM re-weighting and DTW time alignment (thesis 7.1)")
register_method("tp-ml", _TP_EM, {**_PLANAR_AUTO, "frame_fit": "likelihood"}, color="tab:red",
                help="DTW alignment, then the frames of maximum likelihood under the human model")
register_method("tp-gmm", "tpinfer:TPGMM", {"planar_axis": "z"}, color="tab:pink",
                help="TP-GMM + GMR (Calinon 2016), K chosen in fit by leave-one-out likelihood")
register_method("tp-planar", _TP, _PLANAR_AUTO, color="tab:cyan",
                help="TP-inference with yaw-only frames, lambda chosen in fit by leave-one-out")
register_method("tp", _TP, color="tab:blue", help="the thesis' TP-inference (rigid 3-D Procrustes, lambda = 1e-3 m^2)")
register_method("promp", "tpinfer:InteractionProMP", group="baseline", color="tab:green",
                help="interaction ProMP, one Gaussian (Maeda 2014), in world coordinates")
register_method("promp-context", "tpinfer:ContextInteractionProMP", group="baseline", color="seagreen",
                help="interaction ProMP in the robot's frame, conditioned on the known frames")
register_method("promp-mixture", "tpinfer:MixtureInteractionProMP", group="baseline", color="tab:olive",
                help="the thesis' benchmark: Ewerton 2015's mixture of interaction ProMPs")
register_method("dmp", "tpinfer:DMPInteractionPrimitive", group="baseline", color="tab:purple",
                help="DMP interaction primitive (eq 2.13-2.21)")
register_method("mean", "tpinfer:MeanTrajectory", group="baseline", color="black",
                help="the training mean, no inference")
register_method("tp-planar-true", _TP, _PLANAR_AUTO, group="ceiling", true_frames=True, color="tab:gray",
                help="tp-planar given the test demonstration's true task frames")
register_method("oracle", "scenarios.methods.bound:Oracle", group="ceiling", color="tab:orange",
                help="the test demonstration's own robot movement")


def recommended() -> str:
    """The name of the recommended preset."""
    return next(p.name for p in REGISTRY.values() if p.recommended)


#: The recommended method (the CLI's default).
RECOMMENDED: str = recommended()
#: Built-in method names, in the order the CLI lists them.
BUILTIN_METHODS: tuple[str, ...] = tuple(REGISTRY)


class UnknownMethodError(TPInferError, KeyError):
    """The method name is neither built in nor a ``module:Class`` reference."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


class MethodImportError(TPInferError, ImportError):
    """A ``module:Class`` method cannot be imported, is missing, or lacks fit/predict."""


def method_entry(name: str) -> Preset | None:
    """The preset of a built-in method (a spec's name), or None for a user method."""
    try:
        return REGISTRY.get(MethodSpec.parse(name).name)
    except MethodSpecError:
        return None


def method_names(group: str | None = None) -> list[str]:
    """The built-in method names (of one group)."""
    return [n for n, p in REGISTRY.items() if group in (None, p.group)]


def check_method(spec: str | MethodSpec) -> str:
    """Validate a method spec without fitting anything; return its canonical form.

    The estimator is constructed once (a constructor that fails, fails the command, not every episode).

    Raises :class:`UnknownMethodError`, :class:`MethodImportError`,
    :class:`scenarios.methods.spec.MethodSpecError` or :class:`tpinfer.ParameterError`
    (a keyword the estimator does not take, a value it refuses) with a message saying what to fix.
    """
    ms = MethodSpec.parse(spec)
    make_method(ms)
    return str(ms)


def _estimator_class(ms: MethodSpec) -> type:
    """The estimator class of a spec: the preset's or the user's."""
    preset = REGISTRY.get(ms.name)
    if preset is not None:
        return preset.estimator_class()
    if ms.is_user:
        return user_class(ms.name)
    raise UnknownMethodError(f"unknown method {ms.name!r}; choose one of {', '.join(REGISTRY)} (tpinfer-sim "
                             "methods lists them) or give your own as module:Class (see examples/my_method.py)")


def _init_names(cls: type) -> set[str] | None:
    """The keyword names ``cls()`` takes, or None when it takes ``**kwargs``."""
    try:
        params = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    return {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def _check_params(ms: MethodSpec, cls: type) -> None:
    names = _init_names(cls)
    bad = [] if names is None else [k for k, _ in ms.params if k not in names]
    if bad:
        raise ParameterError(f"method {str(ms)!r}: {cls.__name__} has no parameter {', '.join(map(repr, bad))}; "
                             f"its parameters: {', '.join(sorted(names)) or 'none'}")


def fact_params(cls: type, facts: TaskFacts | None, given: Mapping[str, Any]) -> dict[str, Any]:
    """What a frame-based estimator reads of a task's facts: the same rule for every task and method.

    For a class whose ``__init__`` takes ``human_frames`` and ``robot_frames`` (the TP family,
    and a user's class with the same contract), unless ``given`` sets them:

    * ``human_frames``: the human's seat and the object frames (what the human's movement is
      seen from; a part adds no parameter of its own, so no part);
    * ``robot_frames``: the robot's seat, the robot's known start frames (its own cup) and the
      object frames;
    * ``loo_known`` (if the class takes it): the frames known at prediction time;
    * ``held_yaw`` (if the class takes it and its frames are yaw-only, ``planar_axis`` set):
      ``{object: reference}`` of the yaw-symmetric objects, whose yaw the movement cannot show.

    For a class whose ``__init__`` takes ``frame`` and ``context_frames`` (the context ProMP,
    :class:`tpinfer.ContextInteractionProMP`), unless ``given`` sets them:

    * ``frame``: the robot's seat (the robot plans in its own base frame);
    * ``context_frames``: the other frames known at prediction time (the human's seat, the
      robot's start frames), i.e. ``facts.known()`` without ``frame``.
    """
    names = _init_names(cls) or set()
    if facts is not None and {"frame", "context_frames"} <= names:
        frame = given.get("frame", facts.seat("robot"))
        ctx = {"frame": frame, "context_frames": tuple(n for n in facts.known() if n != frame)}
        return {k: v for k, v in ctx.items() if k not in given}
    if facts is None or not {"human_frames", "robot_frames"} <= names:
        return {}
    out: dict[str, Any] = {
        "human_frames": (facts.seat("human"), *facts.objects()),
        "robot_frames": (facts.seat("robot"), *facts.starts("robot"), *facts.objects()),
    }
    if "loo_known" in names:
        out["loo_known"] = facts.known()
    held = facts.yaw_symmetric()
    if "held_yaw" in names and held and given.get("planar_axis") is not None:
        out["held_yaw"] = held
    return {k: v for k, v in out.items() if k not in given}


def make_method(spec: str | MethodSpec, task: Any = None, seed: int | None = None) -> BoundMethod:
    """A new, unfitted :class:`BoundMethod` for ``spec`` on ``task``.

    Args:
        spec: a method spec (``tp-auto-rec``, ``tp-auto(frame_fit='match')``, ``module:Class(k=1)``).
        task: the :class:`scenarios.tasks.base.Task` the method is used on (its ``facts``); None: none.
        seed: the episode seed; an estimator that takes ``random_state`` and is not given one gets
            ``seed % 2**32``.
    """
    ms = MethodSpec.parse(spec)
    cls = _estimator_class(ms)
    _check_params(ms, cls)
    preset = REGISTRY.get(ms.name)
    facts = getattr(task, "facts", None) if task is not None else None
    given = {**(preset.params if preset else {}), **ms.kwargs}
    kwargs = {**fact_params(cls, facts, given), **given}
    if "random_state" in (_init_names(cls) or set()) and "random_state" not in kwargs and seed is not None:
        kwargs["random_state"] = int(seed) % 2**32
    try:
        model = cls(**kwargs)
    except TPInferError as exc:
        raise type(exc)(f"method {str(ms)!r}: {_text(exc)}") from None
    except Exception as exc:
        raise MethodImportError(f"method {str(ms)!r}: {cls.__name__}(...) failed ({type(exc).__name__}: "
                                f"{_text(exc)}); a user method must be constructible from its spec's keyword "
                                "arguments") from exc
    params = model.get_params() if callable(getattr(model, "get_params", None)) else dict(ms.params)
    return BoundMethod(str(ms), model, true_frames=bool(preset and preset.true_frames), facts=facts, params=params)


def _text(exc: BaseException) -> str:
    """An exception's message, or its class name when its ``str()`` fails."""
    try:
        return str(exc)
    except Exception:
        return type(exc).__name__


def user_class(name: str) -> type:
    """The class of a user's ``module:Class`` or ``path/file.py:Class``, checked for ``fit`` and ``predict``."""
    mod_name, _, cls_name = name.rpartition(":")
    if not mod_name or not cls_name:
        raise MethodImportError(f"method {name!r}: write a user method as module:Class or path/to/file.py:Class, "
                                "e.g. examples/my_method.py:NearestDemo")
    try:
        mod = import_user_module(mod_name, MethodImportError, what="method")
    except MethodImportError:
        raise
    except ImportError as exc:
        raise MethodImportError(f"method {name!r}: cannot import module {mod_name!r} ({exc}); check the name and "
                                "that its folder is on PYTHONPATH (or give path/to/file.py:Class)") from exc
    except Exception as exc:
        raise MethodImportError(f"method {name!r}: importing {mod_name!r} raised {type(exc).__name__}: {exc}") from exc
    obj: Any = mod
    for part in cls_name.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise MethodImportError(f"method {name!r}: module {mod_name!r} has no attribute {cls_name!r}")
    if not inspect.isclass(obj):
        raise MethodImportError(f"method {name!r}: {cls_name!r} is not a class")
    missing = [m for m in ("fit", "predict") if not callable(getattr(obj, m, None))]
    if missing:
        raise MethodImportError(f"method {name!r}: class {cls_name!r} lacks {' and '.join(missing)}; a method "
                                "needs fit(demos) and predict(human)")
    return obj


def describe(name: str) -> dict[str, Any]:
    """One preset as ``tpinfer-sim methods --json`` lists it: name, group, recommended, help, params."""
    p = REGISTRY[name]
    cls = p.estimator_class()
    model = cls(**p.params)
    params = model.get_params() if callable(getattr(model, "get_params", None)) else dict(p.params)
    return {"name": p.name, "group": p.group, "recommended": p.recommended, "help": p.help,
            "estimator": p.estimator.replace(":", "."), "params": params}


__all__ = ["BUILTIN_METHODS", "GROUPS", "RECOMMENDED", "REGISTRY", "MethodImportError", "Preset",
           "UnknownMethodError", "check_method", "describe", "fact_params", "make_method", "method_entry",
           "method_names", "recommended", "register_method", "user_class"]
