"""tpinfer: task-parameter inference for human-robot interaction (numpy + scipy only).

The thesis' TP-inference approach (task-driven task-parameterized model,
weighted Procrustes inference, product-of-Gaussians retrieval) and the
benchmark methods, all with one ``fit`` / ``predict`` API returning a
:class:`Prediction`.
"""

from tpinfer.demonstration import (
    DEFAULT_STEPS,
    Demonstration,
    Prediction,
    check_demonstrations,
    resample,
)
from tpinfer.errors import (
    DataFileError,
    DegenerateInputError,
    InsufficientDataError,
    NonFiniteError,
    NotARotationError,
    NotFittedError,
    ParameterError,
    ShapeError,
    SingularFrameError,
    TPInferError,
    UnknownFrameError,
)
from tpinfer.frames import Frame

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_STEPS",
    "Demonstration",
    "Frame",
    "Prediction",
    "check_demonstrations",
    "resample",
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
    "__version__",
]
