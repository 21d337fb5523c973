"""One episode: its spec, the split, fit and predict, execution in the physical scene, the scores, the record.

``run(spec)`` (:mod:`scenarios.episode.pipeline`) is the straight pipeline; the
other modules are its steps: :mod:`~scenarios.episode.spec` (what to run, the
seeds), :mod:`~scenarios.episode.split` (the demonstrations and the protocol's
split), :mod:`~scenarios.episode.online` (prediction from part of the human
movement), :mod:`~scenarios.episode.execute` (the physical scene),
:mod:`~scenarios.episode.score` (the thesis' metrics) and
:mod:`~scenarios.episode.record` (the one result type).
"""

from scenarios.episode.execute import (
    SAFETY_PREDICATE,
    execute_trajectory,
    execute_with_video,
    fluency_fields,
    physical_fields,
)
from scenarios.episode.pipeline import (
    MethodOutcome,
    execute_episode,
    fit_and_predict,
    fit_method,
    offline_fields,
    predict,
    prepare,
    run,
    run_episode,
)
from scenarios.episode.record import (
    KEY_FIELDS,
    TIMING_KEYS,
    EpisodeRecord,
    RecordError,
    code_version,
    failure_reason,
    jsonable,
    record_keys,
)
from scenarios.episode.score import frame_errors, jerk_profile, prediction_fields, scores, unseen_relations
from scenarios.episode.spec import (
    MAX_REPLAN_HZ,
    PROTOCOLS,
    SOURCE_FIELDS,
    THESIS_PROTOCOLS,
    EpisodeSpec,
    EpisodeSpecError,
    check_episode,
    check_observe,
    demos_seed,
    episode_seed,
    resolve_task,
    stable_seed,
    variability_setting,
)
from scenarios.episode.split import (
    all_positions,
    check_layouts,
    clear_demo_cache,
    demonstrations,
    episode_split,
    generate_task_demos,
    known_frames,
    numbered_demos,
    split,
)
from scenarios.layout.instance import robot_duration
from tpinfer import TPInferError

__all__ = ["KEY_FIELDS", "MAX_REPLAN_HZ", "PROTOCOLS", "SAFETY_PREDICATE", "SOURCE_FIELDS", "THESIS_PROTOCOLS",
           "TIMING_KEYS", "EpisodeRecord", "EpisodeSpec", "EpisodeSpecError", "MethodOutcome", "RecordError",
           "TPInferError", "all_positions", "check_layouts", "check_episode", "check_observe", "clear_demo_cache",
           "code_version", "demonstrations", "demos_seed", "episode_seed", "episode_split", "execute_episode",
           "execute_trajectory", "execute_with_video", "failure_reason", "fit_and_predict", "fit_method",
           "fluency_fields", "frame_errors", "generate_task_demos", "jerk_profile", "jsonable", "known_frames",
           "numbered_demos", "offline_fields", "physical_fields", "predict", "prediction_fields", "prepare",
           "record_keys", "resolve_task", "robot_duration", "run", "run_episode", "scores", "split", "stable_seed",
           "unseen_relations", "variability_setting"]
