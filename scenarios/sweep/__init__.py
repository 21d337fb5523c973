"""Sweeps: the plan of episodes, supervised child processes, the resumable results file, the runner."""

from scenarios.episode import KEY_FIELDS, EpisodeSpec, jsonable
from scenarios.sweep.isolation import BLAS_ENV, DEFAULT_TIMEOUT_S, pin_blas
from scenarios.sweep.plan import plan_sweep
from scenarios.sweep.runner import (
    EXECUTORS,
    available_cores,
    episode_job,
    run_isolated_episode,
    run_sweep,
    worker_count,
)
from scenarios.sweep.store import (
    LOCK_FILE,
    RESULTS_FILE,
    FolderLock,
    ResultsWriter,
    SweepError,
    SweepLockedError,
    discard_results,
    load_results,
    result_key,
)

__all__ = ["BLAS_ENV", "DEFAULT_TIMEOUT_S", "EXECUTORS", "KEY_FIELDS", "LOCK_FILE", "RESULTS_FILE", "EpisodeSpec",
           "FolderLock", "ResultsWriter", "SweepError", "SweepLockedError", "available_cores", "discard_results",
           "episode_job", "jsonable", "load_results", "pin_blas", "plan_sweep", "result_key",
           "run_isolated_episode", "run_sweep", "worker_count"]
