"""The one result type of an episode: what ``run``, ``execute``, ``view``, ``eval`` and the sweep write.

Every record has every key, whatever failed (DESIGN.md, "Interfaces"): a
method that crashed, a planning error, a dead worker process, an internal
error all give an :class:`EpisodeRecord` with ``success = False`` and a
``failure`` reason, and the numbers that could not be measured as ``None``.
``to_json`` gives the JSON object of ``--json`` and of a line of
``results.jsonl``; ``from_json`` reads one back (keys this version does not
know are kept in :attr:`EpisodeRecord.extra` and written again).
"""

from __future__ import annotations

import functools
import math
import subprocess
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from tpinfer import TPInferError, __version__

#: Keys that are wall-clock measurements: the only ones that differ between two runs of one seed.
TIMING_KEYS: frozenset[str] = frozenset({"wall_time_s", "method_fit_s", "method_predict_s", "physics_wall_s"})

#: Keys that identify an episode of a sweep (with the sweep seed): the resume key.
KEY_FIELDS: tuple[str, ...] = ("task", "position", "demo", "protocol", "method", "seed")


class RecordError(TPInferError, ValueError):
    """A result record is malformed (a missing identity key, a value of the wrong type)."""


@dataclass
class EpisodeRecord:
    """One episode's result.

    Attributes:
        task, position, demo, method, protocol, seed: the episode's identity
            (positions and demonstrations 1-based; ``protocol`` is None for
            ``execute``, whose ``method`` is ``"trajectory"``).
        episode_seed: the seed of the episode's own random draws.
        success: every physical predicate held and nothing failed.
        predicates: ``{name: bool}`` of the task's physical predicates.
        task_error_m: distance at the task point, in [m] (thesis' metric).
        rmse_m: trajectory RMSE against the demonstration, in [m].
        jerk: RMS jerk of the predicted trajectory, in [m/s^3].
        sim_time_s: simulated time, in [s].
        wall_time_s: wall-clock time of the whole episode, in [s].
        failure: None, or a short reason (``"method predict failed: ..."``).
        method_fit_s, method_predict_s: wall-clock time of fit / predict, in [s].
        warnings: MuJoCo warnings raised during the episode.
        physics_steps: physics steps simulated.
        physics_wall_s: wall-clock time spent in MuJoCo's steps (the bare physics), in [s]; a timing.
        tracking_rmse_m: RMSE of the executed tracked point against the plan, in [m].
        held_floor_lift_m: how far the controller raised the plan to keep the held object above the
            table top (``sim.control.held_floor``), in [m]: 0.0 the plan untouched; None: not executed
            (``tracking_rmse_m`` is against the plan before the raise).
        frame_errors: ``{frame: {"position_m", "yaw_deg"}}`` of each frame the method inferred,
            against the test demonstration's true frame ({} for a method that infers none).
        unseen_frame_relations: the pairs ``[first, second]`` of the method's robot-model frames that
            sit relative to each other as no training demonstration showed (the prediction's
            ``info["frame_relations"]``, :mod:`tpinfer.frame_relations`): [] none; None: the method
            does not report them.
        video: the video written, or None (none asked, or none written).
        trajectory: the ``--trajectory`` file of ``execute``, else None.
        data: the ``--data`` file or folder the demonstrations came from; None for the generator.
        setups: the ``--setups`` file of the user's table layouts; None for the task's own.
        vary: ``"NAME=VALUE"`` of ``--vary`` (the generator's variability changed), else None.
        observe: the fraction of the human movement the method saw before predicting (``--observe``),
            in (0, 1]; None: not given (the whole movement, as 1.0).
        replan_hz: the re-prediction rate while the human moves (``--replan-hz``), in [Hz], or None.
        robot_start_s: the robot's first move, from the human's start, in [s].
        completion_time_s: the end of the robot's plan (the task done but for the final settle), from
            the human's start, in [s] (``scenarios.protocol.fluency_fields``).
        human_idle_s: how long the human, done with his movement, waits for the task to be done, in [s].
        min_human_robot_distance_m: smallest distance between robot and human geoms (the safety
            capsules of the hand, forearm, upper arm and torso, objects the human holds) over the
            episode, in [m] (capped at 1 m; ``sim.safety``).
        closest_human_part: the human part of that least distance (``"hand"``, ``"forearm"``,
            ``"upper_arm"``, ``"torso"``, ``"object:<name>"``), or None.
        separation_violation: the first sample below the protective separation distance
            (``sim.safety.SeparationPolicy``): ``{"time_s", "part", "distance_m", "required_m"}``, or None.
        min_separation_margin_m: the least distance minus protective distance over the samples
            where the robot moved near the human, in [m]; None: it never came within it.
        separation_slowed_s: the seconds the controller's speed and separation reaction added to the robot's
            plan (``sim.speed_scaling``: slowed or held while the human was near), or None.
        handover_s: in a handover, when the human let go of the offered object (the robot's grasp
            held it: ``sim.handover``), from the human's start, in [s]; None: no handover, or none happened.
        robot_hold_s: how long the robot's plan waits for the human before entering the shared
            workspace (``--observe`` < 1; ``scenarios.online.hold_for_human``), in [s].
        phase_estimate: the method's estimate of the observed fraction (``--observe`` < 1), or None.
        predictions: how many predictions the robot's plan was made of (1, more with ``--replan-hz``).
        robot_duration_s: the duration of the robot's plan, in [s] (:mod:`scenarios.episode.plan`: the method's
            own, or the training demonstrations' mean or pace; never the test demonstration's).
        robot_duration_source: where it came from: ``"method"``, ``"mean"`` or ``"pace"``
            (``"demonstration"`` for ``execute``, which plays a given trajectory over the demonstration's own).
        plan_slowed_s: the seconds the speed limit added to the plan (its steps faster than the training
            demonstrations' peak speed stretched to it: ``scenarios.episode.plan.speed_limited``), included in
            ``robot_duration_s``; 0.0 none; None where no plan was made.
        demo_robot_duration_s: the test demonstration's own robot duration, in [s] (for comparison only).
        layout: the test demonstration's table layout (:meth:`scenarios.layout.setups.Setup.to_dict`: seats,
            the robot's cup spot, the placement region), or None where the episode did not get that far.
        method_params: the method's resolved estimator parameters (``get_params()``: the preset's, the spec's
            and what it read of the task's facts); None where no method was built.
        code_version: the version of the code that ran the episode (:func:`code_version`).
        extra: keys written by another version of the project, kept as they are.
    """

    task: str
    position: int
    demo: int
    method: str
    protocol: str | None
    seed: int
    episode_seed: int | None = None
    success: bool = False
    predicates: dict[str, bool] = field(default_factory=dict)
    task_error_m: float | None = None
    rmse_m: float | None = None
    jerk: float | None = None
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    failure: str | None = None
    method_fit_s: float | None = None
    method_predict_s: float | None = None
    warnings: int = 0
    physics_steps: int = 0
    physics_wall_s: float | None = None
    tracking_rmse_m: float | None = None
    held_floor_lift_m: float | None = None
    frame_errors: dict[str, dict[str, float]] = field(default_factory=dict)
    unseen_frame_relations: list[list[str]] | None = None
    video: str | None = None
    trajectory: str | None = None
    data: str | None = None
    setups: str | None = None
    vary: str | None = None
    observe: float | None = None
    replan_hz: float | None = None
    robot_start_s: float | None = None
    completion_time_s: float | None = None
    human_idle_s: float | None = None
    min_human_robot_distance_m: float | None = None
    closest_human_part: str | None = None
    separation_violation: dict[str, Any] | None = None
    min_separation_margin_m: float | None = None
    handover_s: float | None = None
    separation_slowed_s: float | None = None
    robot_hold_s: float | None = None
    phase_estimate: float | None = None
    predictions: int | None = None
    robot_duration_s: float | None = None
    robot_duration_source: str | None = None
    plan_slowed_s: float | None = None
    demo_robot_duration_s: float | None = None
    layout: dict[str, Any] | None = None
    method_params: dict[str, Any] | None = None
    code_version: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("task", "method"):
            if not isinstance(getattr(self, name), str):
                raise RecordError(f"episode record: {name} must be a string, got {getattr(self, name)!r}")
        for name in ("position", "demo", "seed"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | np.integer):
                raise RecordError(f"episode record: {name} must be an integer, got {val!r}")
            setattr(self, name, int(val))
        self.success = bool(self.success) and self.failure is None
        self.predicates = {str(k): bool(v) for k, v in dict(self.predicates).items()}
        if self.unseen_frame_relations is not None:
            self.unseen_frame_relations = [[str(n) for n in pair] for pair in self.unseen_frame_relations]
        for name in ("task_error_m", "rmse_m", "jerk", "tracking_rmse_m", "held_floor_lift_m", "method_fit_s",
                     "method_predict_s", "observe", "robot_start_s", "completion_time_s", "human_idle_s",
                     "min_human_robot_distance_m", "robot_hold_s", "phase_estimate", "robot_duration_s",
                     "demo_robot_duration_s", "plan_slowed_s", "physics_wall_s", "min_separation_margin_m",
                     "handover_s", "separation_slowed_s"):
            setattr(self, name, _finite_or_none(getattr(self, name)))
        self.sim_time_s = _finite_or_none(self.sim_time_s) or 0.0
        self.wall_time_s = _finite_or_none(self.wall_time_s) or 0.0
        self.warnings, self.physics_steps = int(self.warnings), int(self.physics_steps)
        if self.failure is not None:
            self.failure = str(self.failure)
        if self.method_params is not None:
            self.method_params = jsonable(dict(self.method_params))
        if self.layout is not None:
            self.layout = jsonable(dict(self.layout))
        if self.separation_violation is not None:
            self.separation_violation = jsonable(dict(self.separation_violation))

    # ------------------------------------------------------------------ construction
    @classmethod
    def failed(cls, failure: str, **identity: Any) -> EpisodeRecord:
        """A record of an episode that failed before (or outside) physics: every key, ``success`` False."""
        return cls(**identity, failure=str(failure))

    def update(self, **values: Any) -> EpisodeRecord:
        """A copy with ``values`` set (validated again)."""
        known = {f.name for f in fields(self)}
        extra = {k: v for k, v in values.items() if k not in known}
        rec = replace(self, **{k: v for k, v in values.items() if k in known})
        if extra:
            rec.extra = {**rec.extra, **extra}
        return rec

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict[str, Any]:
        """The JSON object (every key; numpy values as Python numbers; NaN/inf as None)."""
        d = asdict(self)
        extra = d.pop("extra")
        return jsonable({**extra, **d})

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> EpisodeRecord:
        """A record from :meth:`to_json`'s object (or a line of an older ``results.jsonl``)."""
        if not isinstance(obj, dict):
            raise RecordError(f"episode record: expected a JSON object, got {type(obj).__name__}")
        missing = [k for k in KEY_FIELDS if k not in obj]
        if missing:
            raise RecordError(f"episode record lacks {', '.join(missing)}")
        known = {f.name for f in fields(cls)} - {"extra"}
        extra = {k: v for k, v in obj.items() if k not in known}
        try:
            return cls(**{k: v for k, v in obj.items() if k in known}, extra=extra)
        except TypeError as exc:
            raise RecordError(f"episode record: {exc}") from None

    # read-only mapping access, so code written for the former result dicts keeps working
    def __getitem__(self, name: str) -> Any:
        if name in self.extra:
            return self.extra[name]
        if name == "extra" or name not in record_keys():
            raise KeyError(name)
        return getattr(self, name)

    def get(self, name: str, default: Any = None) -> Any:
        """``record[name]``, or ``default`` when the record has no such key."""
        try:
            return self[name]
        except KeyError:
            return default

    def keys(self) -> list[str]:
        """Every key of :meth:`to_json`."""
        return [*record_keys(), *self.extra]

    def items(self) -> list[tuple[str, Any]]:
        """``(key, value)`` of every key."""
        return [(k, self[k]) for k in self.keys()]

    def __iter__(self):
        return iter(self.keys())

    def __len__(self) -> int:
        return len(self.keys())

    @property
    def key(self) -> tuple:
        """The resume key of a sweep (:data:`KEY_FIELDS`)."""
        return tuple(getattr(self, k) for k in KEY_FIELDS)


def record_keys() -> tuple[str, ...]:
    """Every key of a record's JSON object, in declaration order."""
    return tuple(f.name for f in fields(EpisodeRecord) if f.name != "extra")


def _finite_or_none(val: Any) -> float | None:
    if val is None:
        return None
    try:
        f = float(val)
    except (TypeError, ValueError):
        raise RecordError(f"episode record: expected a number or None, got {val!r}") from None
    return f if math.isfinite(f) else None


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays as Python numbers/lists and NaN/inf as None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj



def failure_reason(what: str, exc: BaseException) -> str:
    """A record's ``failure``: ``what`` and the exception's type and first line, at most 300 characters."""
    try:
        text = str(exc).strip()
    except Exception:  # an exception whose __str__ fails is still a reason
        text = ""
    msg = text.splitlines()[0] if text else ""
    return f"{what}: {type(exc).__name__}{': ' + msg if msg else ''}"[:300]


@functools.cache
def code_version() -> str:
    """The version of the code: the package version, and the git commit when run from a checkout
    (``0.1.0+g1a2b3c4d5e6f``, ``-dirty`` with uncommitted changes). Computed once per process."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return __version__
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{out}" if out else __version__
