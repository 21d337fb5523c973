"""Feasibility checks of a setup: reach of the Jaco and of the human, the table's edges, clearance.

A setup whose targets are out of the Jaco's (or the human's) reach, off the
table, or whose carried cups would run through a standing object raises
:class:`UnreachableSetupError` naming the point and what to move. The task
files call these on every demonstration they generate, so a user's setup
(``Setup`` of their own) is checked before any physics runs.
"""

from __future__ import annotations

import numpy as np

from scenarios.layout.setups import CUP, TABLE_SIZE, TABLE_Z, Setup
from sim.constants import SHOULDER_HEIGHT
from tpinfer import TPInferError

#: Jaco reach test, horizontal distance from the base, in [m]: every point of a
#: robot movement must lie in ``REACH_PATH``; grasp and placement targets (where
#: the hand must be precise and top-down) in ``REACH_TARGET`` (keep the
#: placements within ~0.35-0.65 m of the base; the arm reaches ~0.9 m).
REACH_PATH = (0.15, 0.75)
REACH_TARGET = (0.30, 0.68)
#: Highest point a robot movement may ask for, above the table top, in [m].
REACH_TOP = 0.55
#: Largest distance of a robot point from the Jaco's shoulder (0.2755 m above the base), in [m]
#: (the controller accepts 0.80 m; keep a margin).
REACH_SHOULDER = 0.76
#: Human reach from the frame origin on the table edge, in [m].
HUMAN_REACH = 0.65


class UnreachableSetupError(TPInferError, ValueError):
    """A setup puts a target out of the Jaco's (or the human's) reach, or off the table."""



def check_on_table(point, what: str, setup: Setup, margin: float = 0.04, fix: str = "move the placement region"
                   ) -> None:
    """Raise :class:`UnreachableSetupError` when a world point is off the table top (``fix``: the hint)."""
    x, y = float(point[0]), float(point[1])
    hx, hy = 0.5 * TABLE_SIZE[0] - margin, 0.5 * TABLE_SIZE[1] - margin
    if abs(x) > hx or abs(y) > hy:
        raise UnreachableSetupError(
            f"{setup.name}: {what} at ({x:.3f}, {y:.3f}) m is off the {TABLE_SIZE[0]} x {TABLE_SIZE[1]} m "
            f"table (keep |x| <= {hx:.2f}, |y| <= {hy:.2f}); {fix}"
        )


def check_reach(setup: Setup, points, what: str, *, target: bool = False) -> None:
    """Raise :class:`UnreachableSetupError` if a robot point is out of the Jaco's reach.

    Args:
        points: (3,) or (K, 3) world points, in [m].
        what: what the points are, for the message (``"the human's cup placement"``).
        target: the points are grasp/placement targets (tighter band
            :data:`REACH_TARGET`), else path points (:data:`REACH_PATH`).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    base = np.asarray(setup.robot_base)
    d = np.hypot(pts[:, 0] - base[0], pts[:, 1] - base[1])
    d_sh = np.linalg.norm(pts - (base + np.array([0.0, 0.0, SHOULDER_HEIGHT])), axis=1)
    lo, hi = REACH_TARGET if target else REACH_PATH
    bad = np.flatnonzero((d < lo) | (d > hi) | (d_sh > REACH_SHOULDER) | (pts[:, 2] - TABLE_Z > REACH_TOP)
                         | (pts[:, 2] < TABLE_Z - 1e-6))
    if bad.size:
        i = int(bad[0])
        p = pts[i]
        raise UnreachableSetupError(
            f"{setup.name}: {what} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is {d[i]:.3f} m from the Jaco "
            f"base at ({base[0]:.2f}, {base[1]:.2f}) and {d_sh[i]:.3f} m from its shoulder; the arm needs "
            f"{lo:.2f}-{hi:.2f} m horizontally, <= {REACH_SHOULDER:.2f} m from the shoulder and "
            f"0-{REACH_TOP:.2f} m above the table here: move the robot base or the placement region"
        )


def check_clearance(setup: Setup, points, radius: float, what: str, obstacles, margin: float = 0.015) -> None:
    """Raise :class:`UnreachableSetupError` if a carried cup's path runs through a standing object.

    Args:
        points: (K, 3) centre of the carried cup (of ``radius`` [m] and the
            height of :data:`CUP`) along its carry, world [m].
        obstacles: ``[(name, (x, y), radius, top_z)]`` objects standing on the
            table, in [m].
        margin: horizontal clearance required, in [m].
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    bottom = pts[:, 2] - CUP.centre
    for name, xy, r, top in obstacles:
        low = bottom < top + margin
        d = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
        hit = low & (d < radius + r + margin)
        if hit.any():
            i = int(np.argmax(hit))
            raise UnreachableSetupError(
                f"{setup.name}: {what} passes through {name} at ({xy[0]:.3f}, {xy[1]:.3f}) m "
                f"(clearance {d[i] - radius - r:.3f} m at ({pts[i, 0]:.3f}, {pts[i, 1]:.3f})); move the "
                "robot's cup spot (Setup.robot_cup) or the human's start spots (Setup.human_cups)"
            )


def check_human_reach(setup: Setup, points, what: str) -> None:
    """Raise :class:`UnreachableSetupError` if a point is beyond the human's reach."""
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    o = np.asarray(setup.human_frame.b)
    d = np.hypot(pts[:, 0] - o[0], pts[:, 1] - o[1])
    if d.max() > HUMAN_REACH:
        i = int(np.argmax(d))
        raise UnreachableSetupError(
            f"{setup.name}: {what} at ({pts[i, 0]:.3f}, {pts[i, 1]:.3f}) m is {d[i]:.3f} m from the human's "
            f"table edge; a seated human reaches {HUMAN_REACH:.2f} m: move the placement region closer"
        )
