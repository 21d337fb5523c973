"""Typed errors of the simulator (sim imports neither tpinfer nor scenarios).

A user-caused bad input (a wrong shape, NaN in a plan, an unknown object kind)
raises :class:`SimError` with a message that says what to fix; the command
line catches it alongside ``tpinfer.TPInferError``. Physical failures of an
episode (unreachable target, IK failure, diverging physics) are never raised:
they are results (``EpisodeResult.failure``).
"""

from __future__ import annotations


class SimError(ValueError):
    """A bad input to the simulator (scene, human replay or robot plan)."""


__all__ = ["SimError"]
