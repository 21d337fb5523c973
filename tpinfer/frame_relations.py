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

from tpinfer import kernels
from tpinfer.frames import Frame, gram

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
    return _polar(np.linalg.solve(first.A, np.hstack([second.A, (second.b - first.b)[:, None]])), D)


def _polar(X: np.ndarray, D: int) -> tuple[np.ndarray, np.ndarray]:
    """(offset, orthogonal part) of ``X = [A₁⁻¹ A₂ | A₁⁻¹ (b₂ - b₁)]`` (D, D + 1) (:func:`_relative`)."""
    M = X[:, :D]
    if not _orthogonal(M.tolist()):
        U, _, Vt = np.linalg.svd(M)
        M = U @ Vt
    return X[:, D], M


def _orthogonal(rows: list[list[float]]) -> bool:
    """Whether ``MᵀM = I`` to 1e-9 in every entry (``rows`` the 2 x 2 or 3 x 3 matrix M), written out on floats."""
    diag, off = gram(rows)
    return all(abs(v - 1.0) <= 1e-9 for v in diag) and all(abs(v) <= 1e-9 for v in off)


def _angle(R, ref: np.ndarray) -> float:
    """The angle [rad] of the rotation ``refᵀ R`` (D = 2 or 3: ``tr = (D - 2) + 2 cos θ``); ``R`` an array or its
    entries row-major."""
    D = ref.shape[0]
    flat = R.ravel().tolist() if isinstance(R, np.ndarray) else R
    tr = sum(a * b for a, b in zip(flat, ref.ravel().tolist(), strict=True))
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
        return self._departure(*_relative(frames[self.first], frames[self.second]))

    def _departure(self, off, R) -> dict:
        """:meth:`departure` from the new pair's relative offset and orthogonal part (:func:`_relative`; arrays, or
        lists of their entries, ``R`` row-major)."""
        return self._verdict(math.dist(off.tolist() if isinstance(off, np.ndarray) else off, self.offset.tolist()),
                             _angle(R, self.rotation))

    def _verdict(self, d_off: float, d_turn: float) -> dict:
        """:meth:`departure`'s record from the offset's distance and the turn's angle."""
        unseen = ((d_off > UNSEEN_FACTOR * self.offset_spread and d_off >= UNSEEN_MIN_M)
                  or (d_turn > UNSEEN_FACTOR * self.turn_spread and d_turn >= UNSEEN_MIN_RAD))
        return {"frames": (self.first, self.second), "offset_m": d_off, "train_spread_m": self.offset_spread,
                "turn_rad": d_turn, "train_turn_spread_rad": self.turn_spread, "unseen": bool(unseen)}


def departures(relations: Sequence[FrameRelation], frames: Mapping[str, Frame]) -> list[dict]:
    """:meth:`FrameRelation.departure` of every relation (the same numbers: the relative poses of all pairs by one
    stacked solve, each matrix solved as alone)."""
    if not relations:
        return []
    D = frames[relations[0].first].A.shape[0]
    if kernels.compiled is not None and D in (2, 3):  # compiled (tpinfer.kernels): the same quantities to rounding
        P = len(relations)
        d_off, d_turn, ortho = np.empty(P), np.empty(P), np.empty(P)
        kernels.compiled.departures(np.array([frames[r.first].A for r in relations]),
                                    np.array([frames[r.first].b for r in relations]),
                                    np.array([frames[r.second].A for r in relations]),
                                    np.array([frames[r.second].b for r in relations]),
                                    np.array([r.offset for r in relations]), np.array([r.rotation for r in relations]),
                                    D, d_off, d_turn, ortho)
        return [r._verdict(float(d_off[k]), float(d_turn[k])) if ortho[k]
                else r.departure(frames) for k, r in enumerate(relations)]
    firsts = np.array([frames[r.first].A for r in relations])
    rhs = np.empty((len(relations), D, D + 1))
    for k, r in enumerate(relations):
        second = frames[r.second]
        rhs[k, :, :D] = second.A
        rhs[k, :, D] = second.b - frames[r.first].b
    X = np.linalg.solve(firsts, rhs)
    out = []
    for k, r in enumerate(relations):
        rows = X[k].tolist()
        M = [row[:D] for row in rows]
        if _orthogonal(M):  # the relative rotation itself (the tasks' rotation frames): on Python floats
            out.append(r._departure([row[D] for row in rows], [v for row in M for v in row]))
        else:
            out.append(r._departure(*_polar(X[k], D)))
    return out


def frame_relations(names: Sequence[str], frames: Sequence[Mapping[str, Frame]]) -> tuple[FrameRelation, ...]:
    """:class:`FrameRelation` of every pair of the frames ``names`` over the demonstrations' ``frames``."""
    return tuple(FrameRelation.of(a, b, frames) for a, b in itertools.combinations(names, 2))


__all__ = ["UNSEEN_FACTOR", "UNSEEN_MIN_M", "UNSEEN_MIN_RAD", "FrameRelation", "departures", "frame_relations"]
