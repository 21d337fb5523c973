"""How a model's frames sat relative to each other in training, and whether new frames depart from it.

A task-parameterized model learns from which frame each part of a movement looks the same in
every demonstration (eq 3.2). Two frames whose relative pose did not change across the training
demonstrations cannot be told apart by it: the movement is as consistent in one as in the other,
and the product of Gaussians (eq 3.5-3.6) weighs them alike. When a new situation moves them
apart, the retrieval falls between the two, an extrapolation the training data hold no evidence
for (measured on Test 3's position 1, study test3_default: the robot's cup stands 48 cm from where it stood
relative to the robot in every training setup, and the grasp misses by 12-17 cm: across the line
the training cup spots lie on, the robot frame's grasp Gaussian is as tight as the cup frame's,
and the product lands halfway; ``studies/test3_default/grasp_split.py``).

:class:`FrameRelation` records, for one pair of frames, the second frame's origin and rotation
seen from the first over the training demonstrations; :meth:`FrameRelation.departure` says how
far a new pair departs from them and whether that is beyond anything training showed
(``unseen``: more than :data:`UNSEEN_FACTOR` times the training spread and at least
:data:`UNSEEN_MIN_M` [m] or :data:`UNSEEN_MIN_RAD` [rad]).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tpinfer.frames import Frame

#: A departure counts as unseen beyond this many times the training spread ...
UNSEEN_FACTOR = 3.0
#: ... and when it is at least this large: the offset in [m] ...
UNSEEN_MIN_M = 0.01
#: ... or the turn in [rad] (5°).
UNSEEN_MIN_RAD = math.radians(5.0)


def _relative(first: Frame, second: Frame) -> tuple[np.ndarray, np.ndarray]:
    """``second``'s origin in ``first``'s coordinates, ``A₁⁻¹ (b₂ - b₁)``, and the orthogonal part of
    ``A₁⁻¹ A₂`` (its polar factor: the relative rotation, mirror included, of scaled frames too;
    ``A₁⁻¹ A₂`` itself when it is orthogonal already, as between the tasks' rotation frames)."""
    D = first.A.shape[0]
    X = np.linalg.solve(first.A, np.hstack([second.A, (second.b - first.b)[:, None]]))  # [A₁⁻¹ A₂ | offset]
    M = X[:, :D]
    gram = (M.T @ M).ravel().tolist()
    if max(abs(v - (1.0 if k % (D + 1) == 0 else 0.0)) for k, v in enumerate(gram)) > 1e-9:
        U, _, Vt = np.linalg.svd(M)
        M = U @ Vt
    return X[:, D], M


def _angle(R: np.ndarray, ref: np.ndarray) -> float:
    """The angle [rad] of the rotation ``refᵀ R`` (D = 2 or 3: ``tr = (D - 2) + 2 cos θ``)."""
    D = R.shape[0]
    tr = sum(a * b for a, b in zip(R.ravel().tolist(), ref.ravel().tolist(), strict=True))
    return math.acos(min(1.0, max(-1.0, (tr - (D - 2)) / 2.0)))


@dataclass(frozen=True)
class FrameRelation:
    """The relative pose of frame ``second`` seen from frame ``first`` over the training demonstrations.

    Attributes:
        first, second: the frame names.
        offset: (D,) mean of ``second``'s origin in ``first``'s coordinates (metres for rotation frames).
        offset_spread: RMS distance of the demonstrations' offsets from that mean, in the same units.
        rotation: (D, D) the mean relative rotation (the chordal mean, projected onto the orthogonal matrices).
        turn_spread: RMS angle of the demonstrations' relative rotations from ``rotation``, in [rad].
    """

    first: str
    second: str
    offset: np.ndarray
    offset_spread: float
    rotation: np.ndarray
    turn_spread: float

    @classmethod
    def of(cls, first: str, second: str, frames: Sequence[Mapping[str, Frame]]) -> FrameRelation:
        """The relation of two frames over the training demonstrations' ``frames``."""
        rel = [_relative(f[first], f[second]) for f in frames]
        offsets = np.stack([o for o, _ in rel])
        mean = offsets.mean(axis=0)
        U, _, Vt = np.linalg.svd(np.mean([R for _, R in rel], axis=0))
        ref = U @ Vt
        spread = float(np.sqrt(np.mean(np.sum((offsets - mean) ** 2, axis=1))))
        turn = float(np.sqrt(np.mean([_angle(R, ref) ** 2 for _, R in rel])))
        return cls(first, second, mean, spread, ref, turn)

    def departure(self, frames: Mapping[str, Frame]) -> dict:
        """How far ``frames[first]`` and ``frames[second]`` depart from the training relation.

        Returns:
            ``{"frames": (first, second), "offset_m", "train_spread_m", "turn_rad",
            "train_turn_spread_rad", "unseen"}``: the distance of the new offset from the training
            mean and the training spread (the units of :attr:`offset`), the angle of the new relative
            rotation from the training one and its spread [rad], and whether either departure is
            beyond what training showed (module docstring).
        """
        off, R = _relative(frames[self.first], frames[self.second])
        d_off = math.dist(off.tolist(), self.offset.tolist())
        d_turn = _angle(R, self.rotation)
        unseen = ((d_off > UNSEEN_FACTOR * self.offset_spread and d_off >= UNSEEN_MIN_M)
                  or (d_turn > UNSEEN_FACTOR * self.turn_spread and d_turn >= UNSEEN_MIN_RAD))
        return {"frames": (self.first, self.second), "offset_m": d_off, "train_spread_m": self.offset_spread,
                "turn_rad": d_turn, "train_turn_spread_rad": self.turn_spread, "unseen": bool(unseen)}


def frame_relations(names: Sequence[str], frames: Sequence[Mapping[str, Frame]]) -> tuple[FrameRelation, ...]:
    """:class:`FrameRelation` of every pair of the frames ``names`` over the demonstrations' ``frames``."""
    return tuple(FrameRelation.of(a, b, frames) for a, b in itertools.combinations(names, 2))


__all__ = ["UNSEEN_FACTOR", "UNSEEN_MIN_M", "UNSEEN_MIN_RAD", "FrameRelation", "frame_relations"]
