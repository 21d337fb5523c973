"""Methods: the registry of built-in presets, method specs, user methods, the bound-method wrapper."""

from scenarios.methods.registry import *  # noqa: F403
