"""Table layouts: the setups (positions) of the thesis' app. A, object geometry, the nine placements.

World frame (binding): origin on the floor under the table centre, x along
the 1.4 m table length, y across its 0.7 m width, z up, table top at
``z = 0.75`` m. Frames map local to world, ``x_world = A x_local + b`` with A a
rotation about z. A human or robot frame has its origin on the table edge in
front of the person (robot: at the Jaco base), x pointing into the table,
y to the person's left, z up.

* :class:`Setup`: one table layout (a *position* of app. A): the human frame,
  the robot frame (the Jaco base) and the region of the nine object
  placements; :data:`DEFAULT_SETUPS` the five of the thesis' Fig A.2.
* :func:`placements`: the nine placements of a setup (a 3 x 3 grid with
  jitter, yaw spread per task); :func:`start_spot`: a jittered start pose.
* :class:`CupGeometry`, :data:`CUP`, :data:`TAPERED_CUP`: the cups, from
  :data:`sim.constants.GEOMETRY` (the numbers the MJCF assets use).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.constants import (  # noqa: F401  (re-exported for the task files)
    BOTTLE_HEIGHT,
    GEOMETRY,
    GRASP_BELOW_TOP,
    HOME_PINCH_LOCAL,
    PAPER_SIZE,
    PAPER_THICKNESS,
    PEN_REACH,
    TABLE_SIZE,
    TABLE_TOP_Z,
)
from tpinfer import Frame, TPInferError

if TYPE_CHECKING:
    from scenarios.generator.variability import Variability

#: Table top height above the floor, in [m].
TABLE_Z = TABLE_TOP_Z
#: The tracked point at the Jaco's home pose in the robot frame, in [m]: the pinch site
#: (the pen tip is :data:`PEN_REACH` below it).
HOME_PINCH = HOME_PINCH_LOCAL

# --------------------------------------------------------------------------- objects

@dataclass(frozen=True)
class CupGeometry:
    """A cup's dimensions, in [m]: ``radius`` (largest), ``height``, ``top_radius``.

    The recorded point of a cup is its centre, ``height / 2`` above its bottom.
    """

    radius: float
    height: float
    top_radius: float | None = None

    @property
    def centre(self) -> float:
        """Height of the centre above the bottom, in [m]."""
        return 0.5 * self.height


#: Solid cup of the cup tasks (DESIGN.md: r 3 cm, h 9 cm, 100 g).
CUP = CupGeometry(radius=GEOMETRY["cup"].radius_bottom, height=GEOMETRY["cup"].height)
#: Tapered cup of the tower (r 3.5 cm at the wide end, 2.5 cm at the narrow end).
TAPERED_CUP = CupGeometry(radius=GEOMETRY["tapered_cup"].radius_top, height=GEOMETRY["tapered_cup"].height,
                          top_radius=GEOMETRY["tapered_cup"].radius_bottom)

def robot_neutral(cup: CupGeometry | None) -> tuple[float, float, float]:
    """Start (neutral) point of a robot movement in the robot frame, in [m]: the Jaco's home pose.

    For a cup task it is the held-cup centre under the home pinch site
    (``HOME_PINCH - held_offset``), for the pen (``cup=None``) the pen tip.
    """
    x, y, z = HOME_PINCH
    if cup is None:
        return (x, y, z - PEN_REACH)
    return (x, y, z - held_offset(cup)[2])


def held_offset(cup: CupGeometry) -> tuple[float, float, float]:
    """World offset from a held cup's centre to the pinch site for a top-down grasp, in [m]."""
    return (0.0, 0.0, round(cup.height - GRASP_BELOW_TOP - cup.centre, 6))


# --------------------------------------------------------------------------- setups

@dataclass(frozen=True)
class Setup:
    """One table layout (a *position* of the thesis, app. A, Fig A.2).

    Args:
        name: label used in messages (``"position 1"``).
        human_xy: origin of the human frame on the table edge in front of the
            human, world (x, y) in [m].
        human_yaw: heading of the human frame (x into the table), in [rad].
        robot_xy: the Jaco base (= origin of the robot frame), world (x, y) in [m],
            mounted at table height.
        robot_yaw: heading of the robot frame / base (x into the table), in [rad].
        region: centre of the 3 x 3 grid of placements in the *human* frame,
            (depth, lateral) in [m].
        spacing: grid spacing (depth, lateral) in the human frame, in [m].
        jitter: uniform jitter of each placement around its grid cell, in [m].
        robot_cup: the robot's own cup spot in the robot frame (x, y), in [m].
        human_cups: start spots of the human's objects in the human frame,
            ((x, y), ...) in [m]; the first is used by one-object tasks.
    """

    name: str
    human_xy: tuple[float, float]
    human_yaw: float
    robot_xy: tuple[float, float]
    robot_yaw: float
    region: tuple[float, float] = (0.22, 0.0)
    spacing: tuple[float, float] = (0.07, 0.09)
    jitter: float = 0.01
    robot_cup: tuple[float, float] = (0.30, 0.22)
    human_cups: tuple[tuple[float, float], ...] = ((0.09, -0.22), (0.09, 0.22))

    @property
    def human_frame(self) -> Frame:
        """The human frame (origin on the table top at the edge), world coordinates."""
        return Frame.from_yaw(self.human_yaw, (*self.human_xy, TABLE_Z))

    @property
    def robot_frame(self) -> Frame:
        """The robot frame (origin at the Jaco base on the table top)."""
        return Frame.from_yaw(self.robot_yaw, (*self.robot_xy, TABLE_Z))

    @property
    def robot_base(self) -> tuple[float, float, float]:
        """World position of the Jaco base, in [m]."""
        return (float(self.robot_xy[0]), float(self.robot_xy[1]), TABLE_Z)

    @property
    def human_seat(self) -> tuple[float, float, float]:
        """Where the human sits: 0.3 m behind the table edge, 0.45 m above the table top (shoulder), in [m]."""
        p = self.human_frame.apply([-0.30, 0.0, 0.45])
        return (float(p[0]), float(p[1]), float(p[2]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (stored in demonstration meta)."""
        d = asdict(self)
        return {k: (list(map(list, v)) if k == "human_cups" else (list(v) if isinstance(v, tuple) else v))
                for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Setup:
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        for key in ("human_xy", "robot_xy", "region", "spacing", "robot_cup"):
            if key in kw:
                kw[key] = tuple(float(v) for v in kw[key])
        if "human_cups" in kw:
            kw["human_cups"] = tuple(tuple(float(v) for v in c) for c in kw["human_cups"])
        return cls(**kw)


_HALF_PI = 0.5 * np.pi

#: The five default positions on the 1.4 x 0.7 m table (after Fig A.2): three
#: with human and robot facing each other across the width (left, centre,
#: right) and two with the human at a short end and the robot on a long side.
#: World (x, y) in [m], headings in [deg]; placements = the 3 x 3 grid's
#: distance range from the Jaco base and from the human's table edge:
#:
#: ========  =================  =================  ==============  ==============  ===============
#: position  human edge, yaw    Jaco base, yaw     to Jaco [m]     to human [m]    robot cup spot
#: ========  =================  =================  ==============  ==============  ===============
#: 1         (-0.40, -0.35), 90  (-0.40, 0.35), -90  0.41-0.56       0.15-0.30       (-0.64, 0.07)
#: 2         (0.40, -0.35), 90   (0.40, 0.35), -90   0.41-0.56       0.15-0.30       (0.64, 0.07)
#: 3         (0.00, -0.35), 90   (0.00, 0.35), -90   0.43-0.58       0.13-0.28       (0.24, 0.07)
#: 4         (-0.70, -0.02), 0   (-0.35, 0.35), -90  0.40-0.60       0.18-0.38       (-0.09, 0.09)
#: 5         (0.70, 0.02), 180   (0.35, -0.35), 90   0.40-0.60       0.18-0.38       (0.09, -0.09)
#: ========  =================  =================  ==============  ==============  ===============
DEFAULT_SETUPS: tuple[Setup, ...] = (
    Setup("position 1", human_xy=(-0.40, -0.35), human_yaw=_HALF_PI,
          robot_xy=(-0.40, 0.35), robot_yaw=-_HALF_PI, robot_cup=(0.28, -0.24)),
    Setup("position 2", human_xy=(0.40, -0.35), human_yaw=_HALF_PI,
          robot_xy=(0.40, 0.35), robot_yaw=-_HALF_PI, robot_cup=(0.28, 0.24)),
    Setup("position 3", human_xy=(0.0, -0.35), human_yaw=_HALF_PI,
          robot_xy=(0.0, 0.35), robot_yaw=-_HALF_PI, region=(0.20, 0.0), robot_cup=(0.28, 0.24)),
    Setup("position 4", human_xy=(-0.70, -0.02), human_yaw=0.0,
          robot_xy=(-0.35, 0.35), robot_yaw=-_HALF_PI, region=(0.25, -0.12),
          robot_cup=(0.26, 0.26)),
    Setup("position 5", human_xy=(0.70, 0.02), human_yaw=np.pi,
          robot_xy=(0.35, -0.35), robot_yaw=_HALF_PI, region=(0.25, -0.12),
          robot_cup=(0.26, 0.26)),
)


@dataclass(frozen=True)
class Placement:
    """An object frame of one demonstration: origin on the table top and yaw, world."""

    b: tuple[float, float, float]
    yaw: float

    @property
    def frame(self) -> Frame:
        """The object frame."""
        return Frame.from_yaw(self.yaw, self.b)


def placements(setup: Setup, rng: np.random.Generator, *, yaw_offset: float = 0.0,
               yaw_spread: float = 0.0, count: int = 9) -> list[Placement]:
    """The object frames of a setup's demonstrations (the binding spread).

    Demonstration k (1-based) sits at cell ``((k-1) // 3, (k-1) % 3)`` of a
    3 x 3 grid centred on ``setup.region`` in the human frame: depth offsets
    ``(-1, 0, 1) * spacing[0]`` (near to far from the human), lateral offsets
    ``(-1, 0, 1) * spacing[1]`` (the human's right to left), each jittered
    uniformly within ``+-setup.jitter``. Its yaw is the human frame's yaw
    ``+ yaw_offset + U(-yaw_spread, yaw_spread)``. ``count`` > 9 cycles the grid.
    """
    hf = setup.human_frame
    out = []
    for k in range(count):
        row, col = (k % 9) // 3, (k % 9) % 3
        local = np.array([setup.region[0] + (row - 1) * setup.spacing[0],
                          setup.region[1] + (col - 1) * setup.spacing[1], 0.0])
        local[:2] += rng.uniform(-setup.jitter, setup.jitter, 2)
        b = hf.apply(local)
        yaw = setup.human_yaw + yaw_offset + rng.uniform(-yaw_spread, yaw_spread)
        yaw = float(np.arctan2(np.sin(yaw), np.cos(yaw)))
        out.append(Placement((float(b[0]), float(b[1]), TABLE_Z), yaw))
    return out


def start_spot(setup: Setup, spot, rng: np.random.Generator, var: Variability) -> np.ndarray:
    """World bottom centre (3,) of an object the human picks up at ``spot`` (human frame (x, y), in [m]).

    The spot is jittered uniformly within ``+-var.start_jitter`` (one draw of two numbers from ``rng``).
    """
    local = np.array([*spot, 0.0])
    local[:2] += rng.uniform(-var.start_jitter, var.start_jitter, 2)
    return setup.human_frame.apply(local)


class SetupFileError(TPInferError, ValueError):
    """A ``--setups`` file cannot be read or describes an invalid layout."""


#: Most layouts a ``--setups`` file may hold (a sweep over them is a position each).
MAX_SETUPS = 1000
#: The numeric fields of a layout, with how many numbers each holds (0: one number) and whether it may be
#: negative.
_FIELDS = {"human_xy": (2, True), "human_yaw": (0, True), "robot_xy": (2, True), "robot_yaw": (0, True),
           "region": (2, True), "spacing": (2, False), "jitter": (0, False), "robot_cup": (2, True)}


def check_setup_fields(d: dict[str, Any], where: str) -> None:
    """Every numeric field of a layout's JSON object finite (and spacing, jitter >= 0), else one line naming
    ``where`` and the field.

    Raises:
        SetupFileError: a field that is not a finite number (or pair), a negative spacing or jitter.
    """
    for key, (n, signed) in _FIELDS.items():
        if key not in d:
            continue
        val = d[key]
        nums = [val] if n == 0 else (list(val) if isinstance(val, list | tuple) else [])
        if (n and len(nums) != n) or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in nums) \
                or not all(math.isfinite(v) for v in nums):
            what = "a finite number" if n == 0 else f"a list of {n} finite numbers"
            raise SetupFileError(f"{where}: {key} must be {what} (in [m] or [rad]), got {val!r}")
        if not signed and any(v < 0 for v in nums):
            raise SetupFileError(f"{where}: {key} must be >= 0 [m], got {val!r}")
    cups = d.get("human_cups", [])
    if not isinstance(cups, list | tuple) or not all(
            isinstance(c, list | tuple) and len(c) == 2 and all(isinstance(v, int | float) and not isinstance(v, bool)
                                                                and math.isfinite(v) for v in c) for c in cups):
        raise SetupFileError(f"{where}: human_cups must be a list of [x, y] pairs of finite numbers [m], got {cups!r}")


def load_setups(path: str) -> tuple[Setup, ...]:
    """The user's table layouts of a JSON file: a list of :meth:`Setup.to_dict` objects (positions 1..n).

    Each object needs ``name``, ``human_xy`` [m], ``human_yaw`` [rad], ``robot_xy`` [m] and
    ``robot_yaw`` [rad]; ``region``, ``spacing``, ``jitter``, ``robot_cup`` and ``human_cups`` are
    optional (the defaults of :class:`Setup`). Whether a task can be done on a layout (reach,
    table edges, clearance) is checked when its demonstrations are generated
    (:class:`scenarios.feasibility.UnreachableSetupError`).

    Raises:
        SetupFileError: a missing or unreadable file, not a non-empty list, a missing or wrong field.
    """
    try:
        with open(path) as fh:
            raw = json.load(fh)
    except OSError as exc:
        raise SetupFileError(f"--setups {path!r}: cannot read it ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise SetupFileError(f"--setups {path!r}: not valid JSON ({exc})") from None
    if isinstance(raw, list) and len(raw) > MAX_SETUPS:
        raise SetupFileError(f"--setups {path!r}: {len(raw)} layouts; at most {MAX_SETUPS} are allowed (split the "
                             "file, or draw fewer)")
    if not isinstance(raw, list) or not raw:
        raise SetupFileError(f"--setups {path!r}: give a non-empty JSON list of setups, e.g. "
                             '[{"name": "my table", "human_xy": [-0.4, -0.35], "human_yaw": 1.5708, '
                             '"robot_xy": [-0.4, 0.35], "robot_yaw": -1.5708}]')
    known = {f.name for f in fields(Setup)}
    out = []
    for i, d in enumerate(raw, start=1):
        if not isinstance(d, dict):
            raise SetupFileError(f"--setups {path!r}: setup {i} is not a JSON object")
        missing = [k for k in ("name", "human_xy", "human_yaw", "robot_xy", "robot_yaw") if k not in d]
        unknown = sorted(set(d) - known)
        if missing or unknown:
            raise SetupFileError(f"--setups {path!r}: setup {i} " + (f"lacks {', '.join(missing)}" if missing else
                                 f"has unknown keys {', '.join(unknown)} (known: {', '.join(sorted(known))})"))
        check_setup_fields(d, f"--setups {path!r}: setup {i} ({d.get('name')!r})")
        try:
            setup = Setup.from_dict(d)
            _ = setup.human_frame, setup.robot_frame
            float(setup.human_yaw), float(setup.robot_yaw), float(setup.jitter)
        except (TypeError, ValueError, TPInferError) as exc:
            raise SetupFileError(f"--setups {path!r}: setup {i} ({d.get('name')!r}): {exc}") from None
        out.append(setup)
    return tuple(out)
