"""Methods: task-independent presets of the estimators, method specs, user methods, the bound-method wrapper."""

from scenarios.methods.bound import (
    PARTIAL_RATE_HZ,
    BoundMethod,
    Method,
    MethodOutputError,
    Oracle,
    PartialObservationError,
    accepts_known_frames,
    as_prediction,
    mean_gripper,
    supports_partial,
)
from scenarios.methods.registry import (
    BUILTIN_METHODS,
    GROUPS,
    RECOMMENDED,
    REGISTRY,
    MethodImportError,
    Preset,
    UnknownMethodError,
    check_method,
    describe,
    fact_params,
    make_method,
    method_entry,
    method_names,
    recommended,
    register_method,
    user_class,
)
from scenarios.methods.spec import MethodSpec, MethodSpecError, split_specs

__all__ = ["BUILTIN_METHODS", "GROUPS", "PARTIAL_RATE_HZ", "RECOMMENDED", "REGISTRY", "BoundMethod", "Method",
           "MethodImportError", "MethodOutputError", "MethodSpec", "MethodSpecError", "Oracle",
           "PartialObservationError", "Preset", "UnknownMethodError", "accepts_known_frames", "as_prediction",
           "check_method", "describe", "fact_params", "make_method", "mean_gripper", "method_entry", "method_names",
           "recommended", "register_method", "split_specs", "supports_partial", "user_class"]
