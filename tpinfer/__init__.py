"""tpinfer: task-parameter inference for human-robot interaction (numpy + scipy only).

The thesis' TP-inference approach (task-driven task-parameterized model,
weighted Procrustes inference, product-of-Gaussians retrieval) and the
benchmark methods, all with one ``fit`` / ``predict`` API returning a
:class:`Prediction`.
"""

from tpinfer.baselines import MeanTrajectory
from tpinfer.demonstration import (
    DEFAULT_STEPS,
    Demonstration,
    Prediction,
    check_demonstrations,
    gripper_schedule,
    resample,
)
from tpinfer.dmp_ip import DMP, DMPInteractionPrimitive
from tpinfer.errors import *  # noqa: F403  (every typed error of tpinfer.errors; its __all__ lists them)
from tpinfer.frames import Frame
from tpinfer.metrics import event_step, jerk, rmse, task_point_error
from tpinfer.params import Params, clone
from tpinfer.phase import estimate_phase
from tpinfer.procrustes import ProcrustesResult, procrustes
from tpinfer.promp import InteractionProMP
from tpinfer.promp_context import ContextInteractionProMP
from tpinfer.promp_mixture import MixtureInteractionProMP
from tpinfer.task_driven import TaskDrivenModel
from tpinfer.tp_em import TPInferenceEM
from tpinfer.tp_gmm import TPGMM
from tpinfer.tp_inference import TPInference, retrieve

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_STEPS",
    "Demonstration",
    "Frame",
    "Prediction",
    "check_demonstrations",
    "gripper_schedule",
    "resample",
    "ProcrustesResult",
    "procrustes",
    "TaskDrivenModel",
    "TPInference",
    "TPInferenceEM",
    "retrieve",
    "TPGMM",
    "MeanTrajectory",
    "event_step",
    "jerk",
    "rmse",
    "task_point_error",
    "TPInferError",
    "ShapeError",
    "NonFiniteError",
    "NotARotationError",
    "SingularFrameError",
    "InsufficientDataError",
    "UnknownFrameError",
    "DegenerateInputError",
    "ParameterError",
    "NotFittedError",
    "DataFileError",
    "InteractionProMP",
    "ContextInteractionProMP",
    "MixtureInteractionProMP",
    "DMP",
    "DMPInteractionPrimitive",
    "estimate_phase",
    "Params",
    "clone",
    "__version__",
]
