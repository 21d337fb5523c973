"""Retrieval when two robot-model frames stand as training never showed: reconcile them, step by step.

Where two frames kept one relative pose in every training demonstration, the model cannot tell
from which of the two a part of the movement is seen (:mod:`tpinfer.frame_relations`). In a
direction the relation never varied both frames' Gaussians are equally tight, and when a new
situation moves the frames apart, the product of Gaussians (eq 3.5-3.6) lands halfway between
their answers (Test 3, position 1: the robot's cup 0.49 m from its training spot relative to the
robot, the grasp 170 mm off; ``studies/test3_default/grasp_split.py``).

What the training data do say is in the other directions: at the grasp the robot-cup frame's
Gaussian is tight every way, the robot frame's wide along the line the training cup spots lie
on. The simpler account of the data is that the hand goes with the frame that is at least as
sure in every direction. Here that frame has the authority at that step:

* **Authority** (:func:`authority`): with frame a's precision ``P_a`` and frame b's ``P_b`` turned
  into a's axes by the training relation's mean rotation, the generalised eigenvalues
  ``e_1 <= ... <= e_D`` of ``(P_b, P_a)`` say how much surer b is than a along each direction.
  b is at least as sure in every direction when ``e_1 >= 1``, a when ``e_D <= 1``; the score
  ``log(e_1 e_D)`` is positive when b's largest advantage outweighs its largest disadvantage,
  and b's authority is ``α = 1 / (1 + exp(-k · score))``, with :data:`SHARPNESS` ``k`` (a factor
  e in ``e_1 e_D`` gives b 98 %); smoothed over the steps by a Gaussian of
  :data:`SMOOTH_STEPS` so that the retrieval does not jump where the authority changes hands.
* **Reconciled frames** (:func:`reconciled_frames`): at step t frame a is moved toward the pose
  frame b implies through the training relation (``a* = b ∘ rel⁻¹``) by ``α_t``, and frame b
  toward the pose a implies (``b* = a ∘ rel``) by ``1 - α_t`` (rotations along the geodesic,
  origins along the line): the two then agree at the answer of the frame with the authority.
  Pairs are taken in the order of :func:`tpinfer.frame_relations.frame_relations`, each on the
  poses the pairs before it left.
* The retrieval is eq 3.3-3.6 with these per-step frames (:func:`retrieve_per_step`).

Only pairs flagged ``unseen`` are reconciled; everything else is the product as the thesis has it,
so a prediction whose frames training did show is unchanged bit for bit. Rotation frames only (a
scaled or mirrored frame is left to the product).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation
from scipy.special import expit

from tpinfer import kernels
from tpinfer.frame_relations import FrameRelation
from tpinfer.frames import Frame
from tpinfer.retrieval import product_gaussian

#: ``k`` of the authority's logistic (module docstring).
SHARPNESS = 4.0
#: The standard deviation of the authority's smoothing over the steps (of T = 200), in steps.
SMOOTH_STEPS = 4.0
#: The least factor a deferring frame's precisions keep (:func:`deferred_precisions`): the product stays
#: defined where every frame has deferred to another.
MIN_WEIGHT = 1e-9


def authority(relation: FrameRelation, prec_first: np.ndarray, prec_second: np.ndarray) -> np.ndarray:
    """The second frame's authority α_t in [0, 1] over the first, per step (module docstring).

    Args:
        relation: the pair's training relation (its ``rotation`` turns the second frame's axes
            into the first's).
        prec_first, prec_second: (T, D, D) the two frames' local precisions (the robot model's).
    """
    R = relation.rotation
    P_b = R @ prec_second @ R.T
    L_inv = np.linalg.inv(np.linalg.cholesky(prec_first))
    e = np.linalg.eigvalsh(L_inv @ P_b @ np.swapaxes(L_inv, -1, -2))
    score = np.log(np.maximum(e[:, 0], 1e-300)) + np.log(np.maximum(e[:, -1], 1e-300))
    alpha = expit(SHARPNESS * score)  # 1 / (1 + exp(-k score)), without overflow
    return np.clip(gaussian_filter1d(alpha, SMOOTH_STEPS, mode="nearest"), 0.0, 1.0)


def relation_authorities(names: Sequence[str], relations: Sequence[FrameRelation], precisions: np.ndarray
                         ) -> dict[tuple[str, str], np.ndarray]:
    """:func:`authority` of every relation's second frame over its first (a fitted model's, computed once)."""
    idx = {n: i for i, n in enumerate(names)}
    return {(r.first, r.second): authority(r, precisions[idx[r.first]], precisions[idx[r.second]])
            for r in relations}


def _turn(delta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The rotations ``delta`` (T, D, D) scaled in angle by ``w`` (T,): about the same axis, ``w`` times
    the angle (D = 3 by Rodrigues' formula from the axis-angle of ``delta``; D = 2 the plane's angle)."""
    if delta.shape[-1] == 2:
        ang = np.arctan2(delta[:, 1, 0], delta[:, 0, 0]) * w
        c, s = np.cos(ang), np.sin(ang)
        return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    skew = 0.5 * np.stack([delta[:, 2, 1] - delta[:, 1, 2], delta[:, 0, 2] - delta[:, 2, 0],
                           delta[:, 1, 0] - delta[:, 0, 1]], -1)  # sin θ · axis
    ang = np.arctan2(np.linalg.norm(skew, axis=1), 0.5 * (np.trace(delta, axis1=1, axis2=2) - 1.0))
    axis = np.zeros_like(skew)
    big = ang > 1e-12
    if np.any(big & (ang > np.pi - 1e-6)):  # a half turn: the axis from the symmetric part
        return Rotation.from_rotvec(Rotation.from_matrix(delta).as_rotvec() * w[:, None]).as_matrix()
    axis[big] = skew[big] / np.sin(ang[big])[:, None]
    a = ang * w
    K = np.zeros(delta.shape)
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    return np.eye(3) + np.sin(a)[:, None, None] * K + (1.0 - np.cos(a))[:, None, None] * (K @ K)


def _toward(A: np.ndarray, b: np.ndarray, A_to: np.ndarray, b_to: np.ndarray, w: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Per-step poses (T, D, D), (T, D) moved from ``(A, b)`` (per step) toward ``(A_to, b_to)`` by ``w`` (T,):
    the rotation along the geodesic, the origin along the line."""
    return _turn(A_to @ np.swapaxes(A, -1, -2), w) @ A, b + w[:, None] * (b_to - b)


def reconciled_frames(names: Sequence[str], frames: Mapping[str, Frame], relations: Sequence[FrameRelation],
                      unseen: Sequence[tuple[str, str]], authorities: Mapping[tuple[str, str], np.ndarray]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Per-step frames (F, T, D, D) and origins (F, T, D) with every ``unseen`` pair reconciled.

    Args:
        names: the robot model's F frame names; frames: a rotation frame for each.
        relations: the model's training relations; unseen: the (first, second) pairs to reconcile.
        authorities: ``{(first, second): (T,) α}`` of :func:`relation_authorities`.
    """
    T = next(iter(authorities.values())).shape[0]
    A = np.stack([np.broadcast_to(frames[n].A, (T, *frames[n].A.shape)) for n in names])
    b = np.stack([np.broadcast_to(frames[n].b, (T, frames[n].b.shape[0])) for n in names])
    idx = {n: i for i, n in enumerate(names)}
    for rel in relations:
        if (rel.first, rel.second) not in unseen:
            continue
        i, j = idx[rel.first], idx[rel.second]
        alpha = authorities[(rel.first, rel.second)]
        R, off = rel.rotation, rel.offset
        if kernels.compiled is not None and A.shape[-1] in (2, 3):  # the same steps compiled (tpinfer.kernels)
            out = (np.empty(A[i].shape), np.empty(b[i].shape), np.empty(A[j].shape), np.empty(b[j].shape))
            c = np.ascontiguousarray
            if kernels.compiled.reconcile(c(A[i]), c(b[i]), c(A[j]), c(b[j]), c(R), c(off), c(alpha), A.shape[-1],
                                          *out):
                A[i], b[i], A[j], b[j] = out
                continue  # else a step turns by half a turn: the code below
        A_i_star = A[j] @ R.T  # the first frame as the second implies it: a* = b ∘ rel⁻¹
        b_i_star = b[j] - A_i_star @ off
        A_j_star = A[i] @ R  # the second as the first implies it: b* = a ∘ rel
        b_j_star = b[i] + A[i] @ off
        new_i = _toward(A[i], b[i], A_i_star, b_i_star, alpha)
        new_j = _toward(A[j], b[j], A_j_star, b_j_star, 1.0 - alpha)
        (A[i], b[i]), (A[j], b[j]) = new_i, new_j
    return A, b


def retrieve_per_step(means: np.ndarray, precisions: np.ndarray, A: np.ndarray, b: np.ndarray,
                      rotations: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Eq 3.3-3.6 with a frame per step: means (F, T, D), precisions (F, T, D, D), A (F, T, D, D),
    b (F, T, D); ``rotations``: every A is a rotation (its inverse its transpose). Returns the mean
    (T, D) and covariance (T, D, D)."""
    F, T, D = means.shape
    if kernels.compiled is not None and D in (2, 3):  # the same arithmetic compiled (tpinfer.kernels)
        P, h = np.empty((T, D, D)), np.empty((T, D))
        kernels.compiled.world(np.ascontiguousarray(means), np.ascontiguousarray(precisions), np.ascontiguousarray(A),
                               np.ascontiguousarray(b), D, True, bool(rotations), P, h)
        return product_gaussian(P, h)
    a_inv = np.swapaxes(A, -1, -2) if rotations else np.linalg.inv(A)
    prec = np.swapaxes(a_inv, -1, -2) @ precisions @ a_inv  # (F, T, D, D), eq 3.4 as precisions
    mu = np.einsum("ftij,ftj->fti", A, means) + b  # eq 3.3
    return product_gaussian(prec.sum(axis=0), np.einsum("ftij,ftj->ti", prec, mu))


def deferred_precisions(names: Sequence[str], precisions: np.ndarray, pairs: Sequence[tuple[str, str]],
                        authorities: Mapping[tuple[str, str], np.ndarray]) -> np.ndarray:
    """The robot model's local precisions (F, T, D, D) with the less sure frame of each unseen pair deferring to
    the surer one: at step t the first frame's precisions scaled by ``1 - α_t`` and the second's by ``α_t``
    (α the second's :func:`authority`); a frame in several pairs takes every factor.

    Where one frame has the authority the other drops out of the product (eq 3.5-3.6) and nothing is
    moved: the known frames stay where they are (the robot's seat, its cup), and the product of the
    frames of a pair whose authority is shared (α = 1/2) lands where the plain product does.
    """
    idx = {n: i for i, n in enumerate(names)}
    weight = np.ones(precisions.shape[:2])
    for first, second in pairs:
        alpha = authorities[(first, second)]
        weight[idx[first]] *= 1.0 - alpha
        weight[idx[second]] *= alpha
    return precisions * np.maximum(weight, MIN_WEIGHT)[..., None, None]


__all__ = ["SHARPNESS", "SMOOTH_STEPS", "authority", "deferred_precisions", "reconciled_frames",
           "relation_authorities", "retrieve_per_step"]
