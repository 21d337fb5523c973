"""Sweeps: the plan of episodes, supervised child processes, the resumable results file, the runner."""

from scenarios.sweep.runner import *  # noqa: F403
from scenarios.sweep.runner import __all__  # noqa: F401
