"""Frames whose yaw the movement does not show: held at a reference frame's yaw, only the origin fitted.

A round cup's frame turned about the vertical looks the same to the human's
movement, and the demonstrations draw its yaw at random (the generator's
``yaw_spread``; a person puts a cup down at any angle). Inferring that yaw
from the movement then fits noise, and because the robot model's anisotropic
Gaussians in that frame turn with it, a yaw far off bends the robot's answer
(measured on Cuppile, seeds 11-14: every failure of ``tp-em`` and ``tp-ml``
had the cup frame's yaw 36-119° off). ``TPInference(held_yaw={"object": "human"})``
holds such a frame at the reference frame's yaw plus the training
demonstrations' mean relative yaw (circular mean), and fits only its origin:
the origin of least cost under the human model's product of Gaussians at that
yaw (:func:`tpinfer.tp_partial.yaw_cost_curve`, with the origin prior).
Measured on Cuppile, Test 2, seeds 15-20 (never used before; study held_yaw_cuppile, whose
``held_yaw_method.py`` is tp-em with this option): tp-em with the cup's yaw held succeeds on
270/270, tp-em on 267/270 and tp-ml on 260/270, at a median task-point error of 1.4 against 1.0-1.1 mm.

Where the yaw *is* shown, holding it costs accuracy: on Drink, whose pouring
approach depends on the cup frame's yaw, the task-point error rose from 1.1
to 4.9 mm (development seeds 0-1, no physics), so a task declares it, frame by
frame (a yaw-symmetric object, :mod:`scenarios.tasks.facts`). That measurement predates Drink's
declaring its cup yaw-symmetric (every yaw-only TP preset now holds it there) and was not made
again since.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from tpinfer.errors import ParameterError, UnknownFrameError
from tpinfer.frames import Frame
from tpinfer.tp_partial import Prior, yaw_cost_curve


def check_held_yaw(held: Mapping[str, str] | None, human_frames: Sequence[str], axis: int | None) -> dict[str, str]:
    """``held`` as a plain dict, checked: human-model frame names mapped to another frame's name."""
    if held is None:
        return {}
    if not isinstance(held, Mapping) or not all(isinstance(k, str) and isinstance(v, str) for k, v in held.items()):
        raise ParameterError(f"TPInference: held_yaw must map frame names to reference frame names, got {held!r}")
    if held and axis is None:
        raise ParameterError("TPInference: held_yaw needs planar_axis (the yaw is the angle about that axis)")
    for name, ref in held.items():
        if name not in human_frames:
            raise ParameterError(f"TPInference: held_yaw frame {name!r} is not in human_frames {list(human_frames)}")
        if ref == name:
            raise ParameterError(f"TPInference: held_yaw frame {name!r} cannot be its own reference")
    return dict(held)


def yaw_of(A: np.ndarray, axis: int) -> float:
    """The angle [rad] of a rotation about ``axis``."""
    i, j = [k for k in range(3) if k != axis]
    return math.atan2(A[j, i], A[i, i])


def mean_offsets(frames: Sequence[Mapping[str, Frame]], held: Mapping[str, str], axis: int
                 ) -> dict[str, tuple[str, float]]:
    """``{frame: (reference, circular mean of yaw(frame) - yaw(reference) over the demonstrations [rad])}``."""
    return {name: (ref, circular_mean(rel)) for name, (ref, rel) in relative_yaws(frames, held, axis).items()}


def relative_yaws(frames: Sequence[Mapping[str, Frame]], held: Mapping[str, str], axis: int
                  ) -> dict[str, tuple[str, np.ndarray]]:
    """``{frame: (reference, yaw(frame) - yaw(reference) per demonstration (N,) [rad])}`` (what :func:`mean_offsets`
    averages)."""
    out = {}
    for name, ref in held.items():
        missing = [i for i, fr in enumerate(frames) if ref not in fr]
        if missing:
            raise UnknownFrameError(f"TPInference: held_yaw reference {ref!r} of frame {name!r} is missing in "
                                    f"training demonstration {missing[0]}; give it in every demonstration's frames")
        out[name] = (ref, np.array([yaw_of(fr[name].A, axis) - yaw_of(fr[ref].A, axis) for fr in frames]))
    return out


def circular_mean(angles: np.ndarray) -> float:
    """The circular mean of ``angles`` [rad], ``atan2(mean sin, mean cos)``."""
    return math.atan2(float(np.mean(np.sin(angles))), float(np.mean(np.cos(angles))))


def hold(frames: dict[str, Frame], known: Mapping[str, Frame], target: np.ndarray, names: Sequence[str],
         means: np.ndarray, precisions: np.ndarray, offsets: Mapping[str, tuple[str, float]], axis: int,
         priors: Mapping[str, Prior]) -> dict[str, float]:
    """Replace every inferred frame of ``offsets`` in ``frames`` by its held yaw and that yaw's best origin.

    Args:
        frames: every human-model frame (inferred or given), changed in place.
        known: the given frames (never changed).
        target: (m, D) the observed points on the model's first m steps.
        names, means, precisions: the human model's frames, local means (F, T, D), precisions (F, T, D, D).
    Returns:
        ``{frame: held yaw [rad]}``.
    """
    held = {}
    for name, (ref, offset) in offsets.items():
        if name in known:
            continue
        if ref not in frames and ref not in known:
            raise UnknownFrameError(f"TPInference: held_yaw reference {ref!r} of frame {name!r} is neither given "
                                    f"nor inferred; pass it in known_frames")
        theta = yaw_of((frames.get(ref) or known[ref]).A, axis) + offset
        _, origins = yaw_cost_curve(names, means, precisions, target, frames, name, np.array([theta]), axis,
                                    priors.get(name))
        A = np.eye(3)
        i, j = [k for k in range(3) if k != axis]
        A[i, i] = A[j, j] = math.cos(theta)
        A[j, i], A[i, j] = math.sin(theta), -math.sin(theta)
        frames[name] = Frame(A, origins[0])
        held[name] = theta
    return held


__all__ = ["check_held_yaw", "circular_mean", "hold", "mean_offsets", "relative_yaws", "yaw_of"]
