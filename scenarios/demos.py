"""Human-like demonstrations: minimum-jerk segments through via-points in task frames.

The thesis recorded its demonstrations with OptiTrack (ch. 5, app. A); they are
not public, so the tasks generate demonstrations with the same structure and
the same difficulties. This module holds the machinery every task shares:

* :class:`Setup`: one table layout (a *position* of app. A): the human frame,
  the robot frame (the Jaco base) and the region of the nine object
  placements, with :func:`placements` giving the nine placements of a setup
  (a 3 x 3 grid with jitter, yaw spread per task; see :func:`placements`).
* :class:`Variability`: the human variability the thesis names as the cause of
  its failures (§6.1.1, §6.5): vertical overshoot when a light cup is lifted,
  longer/shorter and more/less curved paths (short curvy ones for near
  placements), occasional much bigger movements, speed spread, ~1 mm marker
  noise, the 120 Hz OptiTrack sampling.
* :class:`Via` and :class:`MinJerkPath`: a path through via-points made of
  quintic (minimum-jerk) segments with continuous velocity and zero
  acceleration at every via-point, optional stops and dwells (grasp, release).
* :func:`record`: sample a path at the mocap rate, add marker noise, resample to
  ``T = 200`` time-normalised steps (tpinfer.resample).
* :func:`check_reach`, :func:`check_on_table`, :func:`check_human_reach`,
  :func:`check_clearance`: a setup whose targets are out of the Jaco's (or
  the human's) reach, off the table, or whose carried cups would run through
  a standing object raises :class:`UnreachableSetupError` naming the point.
* :class:`PolylinePath`, :class:`ChainPath`: a fixed polyline (the signature)
  on a min-jerk time law, and paths played one after the other.
* :func:`shift_robot`: the oracle moved by a distance at the task point (the
  validity check of issue 5).
* :func:`execute_trajectory`: play any robot trajectory in the scene of a
  demonstration (the CLI's ``execute`` command).

World frame (binding): origin on the floor under the table centre, x along
the 1.4 m table length, y across its 0.7 m width, z up, table top at
``z = 0.75`` m. Frames map local to world, ``x_world = A x_local + b`` with A a
rotation about z. A human or robot frame has its origin on the table edge in
front of the person (robot: at the Jaco base), x pointing into the table,
y to the person's left, z up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tpinfer import DEFAULT_STEPS, Frame, ParameterError, TPInferError, resample

#: Table top height above the floor, in [m].
TABLE_Z = 0.75
#: Table length along world x and width along world y, in [m].
TABLE_SIZE = (1.4, 0.7)
#: Mocap sampling rate of the thesis' OptiTrack recordings, in [Hz].
MOCAP_RATE = 120.0

#: Jaco reach test, horizontal distance from the base, in [m]: every point of a
#: robot movement must lie in ``REACH_PATH``; grasp and placement targets (where
#: the hand must be precise and top-down) in ``REACH_TARGET`` (issue 5: keep the
#: placements within ~0.35-0.65 m of the base; the arm reaches ~0.9 m).
REACH_PATH = (0.15, 0.75)
REACH_TARGET = (0.30, 0.68)
#: Highest point a robot movement may ask for, above the table top, in [m].
REACH_TOP = 0.55
#: Largest distance of a robot point from the Jaco's shoulder (0.2755 m above the base), in [m]
#: (the controller accepts 0.80 m; keep a margin).
REACH_SHOULDER = 0.76
SHOULDER_HEIGHT = 0.2755
#: The tracked point at the Jaco's home pose in the robot frame, in [m]: the pinch site
#: (sim.scene.HOME_PINCH_LOCAL) and the pen tip 8 cm below it (sim.scene.PEN_REACH).
HOME_PINCH = (0.35, 0.0, 0.30)
PEN_REACH = 0.08
#: Human reach from the frame origin on the table edge, in [m].
HUMAN_REACH = 0.65


class UnreachableSetupError(TPInferError, ValueError):
    """A setup puts a target out of the Jaco's (or the human's) reach, or off the table."""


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
CUP = CupGeometry(radius=0.03, height=0.09)
#: Tapered cup of the tower (r 3.5 cm at the wide end, 2.5 cm at the narrow end).
TAPERED_CUP = CupGeometry(radius=0.035, height=0.09, top_radius=0.025)
#: The bottle of the Drink task: ``height`` from its bottom to the spout, in [m].
BOTTLE_HEIGHT = 0.25
BOTTLE_RADIUS = 0.035
#: Grasp height below the top (rim) of a cup, in [m] (DESIGN.md: 2.5 cm below the rim).
GRASP_BELOW_TOP = 0.025
#: Paper sheet (A4 landscape) and its thickness, in [m].
PAPER_SIZE = (0.297, 0.21)
PAPER_THICKNESS = 0.0005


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


def grid_cell(setup: Setup, k: int) -> np.ndarray:
    """World (x, y) of the grid cell of demonstration ``k`` (1-based), without jitter."""
    row, col = ((k - 1) % 9) // 3, ((k - 1) % 9) % 3
    local = [setup.region[0] + (row - 1) * setup.spacing[0], setup.region[1] + (col - 1) * setup.spacing[1], 0.0]
    return setup.human_frame.apply(local)[:2]


def start_spot(setup: Setup, spot, rng: np.random.Generator, var: Variability) -> np.ndarray:
    """World bottom centre (3,) of an object the human picks up at ``spot`` (human frame (x, y), in [m]).

    The spot is jittered uniformly within ``+-var.start_jitter`` (one draw of two numbers from ``rng``).
    """
    local = np.array([*spot, 0.0])
    local[:2] += rng.uniform(-var.start_jitter, var.start_jitter, 2)
    return setup.human_frame.apply(local)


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


# --------------------------------------------------------------------------- variability

@dataclass(frozen=True)
class Variability:
    """Human variability of the generated demonstrations (thesis §6.1.1, §6.5).

    Args:
        overshoot: std of the extra vertical lift when a light cup is lifted
            (half-normal), in [m] (§6.5: "because the cup was light weighted,
            different overshoots in vertical direction occurred").
        heavy_overshoot: factor on ``overshoot`` for a heavy object (the bottle
            of Drink: "less overshoot in the vertical direction").
        lift: nominal clearance of a carried cup over its path, in [m].
        curvature: largest lateral bulge of a path, as a fraction of its
            horizontal length.
        near_distance: paths shorter than this are "near", in [m] ...
        near_curvature: ... and get this factor on the curvature (short curvy
            paths of the middle placements, §6.1.1).
        big_move_prob: probability of a much bigger movement (lift and bulge
            scaled by ``big_move_scale``; the two outliers of position 2, §6.1.1).
        big_move_scale: that factor.
        speed: mean hand speed of the human, in [m/s].
        speed_spread: relative uniform spread of the speed between demonstrations.
        robot_speed: mean speed of the demonstrated robot movement, in [m/s].
        robot_spread: relative spread of the robot's speed and transport arc.
        start_jitter: uniform jitter of the human's object start spots, in [m].
        noise: std of the marker noise on the human point, in [m].
        timing: relative spread of each segment's time and each pause of the
            human (its own rhythm: the same path at a different pace, so the
            events fall at different normalised times between demonstrations).
        robot_timing: the same for the demonstrated robot movement (its
            pauses only lengthen: closing and opening need their time).
        robot_noise: std of marker noise on the demonstrated robot movement, in
            [m]; 0 by default: the robot trajectory is what the Jaco executes
            (the oracle), and the sim tracks it as given.
        rate: mocap sampling rate, in [Hz].
    """

    overshoot: float = 0.045
    heavy_overshoot: float = 0.3
    lift: float = 0.06
    curvature: float = 0.22
    near_distance: float = 0.2
    near_curvature: float = 1.8
    big_move_prob: float = 0.12
    big_move_scale: float = 2.0
    speed: float = 0.32
    speed_spread: float = 0.25
    robot_speed: float = 0.2
    robot_spread: float = 0.1
    start_jitter: float = 0.005
    noise: float = 0.001
    timing: float = 0.3
    robot_timing: float = 0.15
    robot_noise: float = 0.0
    rate: float = MOCAP_RATE

    def __post_init__(self) -> None:
        for name in ("overshoot", "heavy_overshoot", "lift", "curvature", "near_distance", "near_curvature",
                     "big_move_scale", "speed_spread", "robot_spread", "start_jitter", "noise", "robot_noise",
                     "timing", "robot_timing"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ParameterError(f"Variability.{name} must be a finite number >= 0, got {v}")
        if not 0.0 <= self.big_move_prob <= 1.0:
            raise ParameterError(f"Variability.big_move_prob must lie in [0, 1], got {self.big_move_prob}")
        rates = (self.speed, self.robot_speed, self.rate)
        if not (np.all(np.isfinite(rates)) and self.speed > 0 and self.robot_speed > 0 and self.rate >= 10):
            raise ParameterError("Variability: speed and robot_speed must be finite and > 0 [m/s], rate finite "
                                 f"and >= 10 [Hz]; got {self.speed}, {self.robot_speed}, {self.rate}")
        if max(self.speed_spread, self.robot_spread, self.timing, self.robot_timing) >= 1:
            raise ParameterError("Variability: speed_spread, robot_spread, timing and robot_timing must be < 1")


@dataclass(frozen=True)
class Style:
    """One demonstration's draw of the variability (what makes it differ from the others)."""

    speed: float
    robot_speed: float
    overshoot: float
    bulge: float
    big: bool
    arc: float

    @classmethod
    def draw(cls, var: Variability, rng: np.random.Generator, *, heavy: bool = False) -> Style:
        """Draw a style; the number and order of draws is fixed (bit-for-bit determinism)."""
        u = rng.uniform(-1.0, 1.0, 4)
        big = bool(rng.uniform() < var.big_move_prob)
        over = abs(float(rng.normal())) * var.overshoot * (var.heavy_overshoot if heavy else 1.0)
        scale = var.big_move_scale if big else 1.0
        return cls(
            speed=var.speed * (1.0 + var.speed_spread * u[0]),
            robot_speed=var.robot_speed * (1.0 + var.robot_spread * u[1]),
            overshoot=over * scale,
            bulge=var.curvature * u[2] * scale,
            big=big,
            arc=var.robot_spread * u[3],
        )

    def bulge_for(self, length: float, var: Variability) -> float:
        """Lateral bulge in [m] of a path of horizontal ``length`` [m]: curvier when near."""
        boost = var.near_curvature if length < var.near_distance else 1.0
        return self.bulge * boost * max(length, 0.08)


# --------------------------------------------------------------------------- min-jerk paths

@dataclass(frozen=True)
class Via:
    """A via-point of a path.

    Args:
        point: (3,) world position, in [m].
        stop: arrive with zero velocity (grasp, release, start of a straight
            vertical move); the first and the last via-points always stop.
        dwell: stay at the point this long after arriving, in [s].
        tag: event name; its arrival time is recorded (``events[tag]``) and,
            with a dwell, its departure (``events[tag + "_end"]``).
        time: duration of the segment that ends here, in [s] (else from the
            path's speed: ``t_min + length / speed``).
    """

    point: np.ndarray
    stop: bool = False
    dwell: float = 0.0
    tag: str | None = None
    time: float | None = None


def _hermite5(p0, v0, p1, v1, T, s):
    """Quintic with zero end accelerations: positions at s in [0, 1] (min-jerk between states)."""
    s = s[:, None]
    s3, s4, s5 = s**3, s**4, s**5
    h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    h1 = s - 6 * s3 + 8 * s4 - 3 * s5
    h4 = -4 * s3 + 7 * s4 - 3 * s5
    h5 = 10 * s3 - 15 * s4 + 6 * s5
    return h0 * p0 + h1 * (v0 * T) + h4 * (v1 * T) + h5 * p1


class MinJerkPath:
    """Minimum-jerk segments through via-points.

    Each segment is the quintic that minimises jerk between its end states
    (position, velocity, zero acceleration). Velocities at non-stop via-points
    follow the neighbours (Catmull-Rom on the segment times), so the path is
    C2 with zero acceleration at every via-point; stop points arrive at rest.

    Args:
        vias: the via-points, at least two.
        speed: speed used to time segments without an explicit ``time``, in [m/s].
        t_min: minimum time of a segment, in [s].
        timing: optional ``(segment_scale (n-1,), dwell_scale (n,))`` factors on
            the segment times and dwells (a demonstration's own rhythm, see
            :func:`draw_timing`).
    """

    def __init__(self, vias: Sequence[Via], speed: float, t_min: float = 0.3,
                 timing: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if len(vias) < 2:
            raise ParameterError("MinJerkPath: needs at least two via-points")
        if not (speed > 0 and np.isfinite(speed)):
            raise ParameterError(f"MinJerkPath: speed must be a finite number > 0 [m/s], got {speed}")
        self.vias = list(vias)
        pts = np.array([np.asarray(v.point, dtype=np.float64) for v in self.vias])
        if pts.shape[1] != 3 or not np.isfinite(pts).all():
            raise ParameterError("MinJerkPath: via-points must be finite (3,) positions")
        n = len(pts)
        seg_T = np.empty(n - 1)
        for i in range(1, n):
            v = self.vias[i]
            seg_T[i - 1] = v.time if v.time is not None else t_min + np.linalg.norm(pts[i] - pts[i - 1]) / speed
        dwell = np.array([v.dwell for v in self.vias], dtype=np.float64)
        if timing is not None:
            seg_scale, dwell_scale = (np.asarray(x, dtype=np.float64) for x in timing)
            if seg_scale.shape != (n - 1,) or dwell_scale.shape != (n,) or not (
                    np.all(seg_scale > 0) and np.all(dwell_scale >= 0)):
                raise ParameterError(f"MinJerkPath: timing needs ({n - 1},) positive segment and ({n},) "
                                     "non-negative dwell factors")
            seg_T = seg_T * seg_scale
            dwell = dwell * dwell_scale
        vel = np.zeros_like(pts)
        for i in range(1, n - 1):
            if not self.vias[i].stop and dwell[i] == 0.0:
                vel[i] = (pts[i + 1] - pts[i - 1]) / (seg_T[i - 1] + seg_T[i])
        # timeline: arrive at via i at t_arr[i], leave at t_arr[i] + dwell
        t_arr = np.zeros(n)
        t = dwell[0]
        self.events: dict[str, float] = {}
        for i in range(n):
            if i > 0:
                t += seg_T[i - 1]
                t_arr[i] = t
                t += dwell[i]
            tag = self.vias[i].tag
            if tag:
                self.events[tag] = float(t_arr[i])
                if dwell[i] > 0:
                    self.events[tag + "_end"] = float(t_arr[i] + dwell[i])
        self.duration = float(t)
        self._pts, self._vel, self._T, self._t_arr, self._dwell = pts, vel, seg_T, t_arr, dwell

    def sample(self, t) -> np.ndarray:
        """Positions (K, 3) at times ``t`` (K,) in [s], clamped to [0, duration]."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        out = np.repeat(self._pts[:1], t.size, axis=0)
        for i in range(len(self._pts)):
            leave = self._t_arr[i] + self._dwell[i]
            out[t >= self._t_arr[i]] = self._pts[i]
            if i + 1 < len(self._pts):
                m = (t >= leave) & (t < self._t_arr[i + 1])
                if m.any():
                    s = (t[m] - leave) / self._T[i]
                    out[m] = _hermite5(self._pts[i], self._vel[i], self._pts[i + 1], self._vel[i + 1],
                                       self._T[i], s)
        return out

    def fractions(self) -> dict[str, float]:
        """Event times as fractions of the duration."""
        return {k: v / self.duration for k, v in self.events.items()}


def draw_timing(n: int, rng: np.random.Generator, spread: float, *, robot: bool = False
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment and per-dwell time factors of a path of ``n`` via-points (a demonstration's rhythm).

    Segment factors are ``U(1 - spread, 1 + spread)``; dwell factors the same
    for the human, ``U(1, 1 + spread)`` for the robot, whose dwells (closing
    1.2 s, opening 0.8 s) are minimums. Always ``2n - 1`` draws.
    """
    seg = 1.0 + spread * rng.uniform(-1.0, 1.0, n - 1)
    u = rng.uniform(-1.0, 1.0, n)
    dwell = 1.0 + spread * (0.5 * (u + 1.0) if robot else u)
    return seg, dwell


def human_path(vias: Sequence[Via], speed: float, rng: np.random.Generator, var: Variability,
               t_min: float = 0.3) -> MinJerkPath:
    """A human movement through ``vias`` with its own rhythm (:func:`draw_timing` with ``var.timing``)."""
    return MinJerkPath(vias, speed, t_min, timing=draw_timing(len(vias), rng, var.timing))


def robot_path(vias: Sequence[Via], speed: float, rng: np.random.Generator, var: Variability,
               t_min: float = 0.5) -> MinJerkPath:
    """A demonstrated robot movement through ``vias`` (:func:`draw_timing` with ``var.robot_timing``)."""
    return MinJerkPath(vias, speed, t_min, timing=draw_timing(len(vias), rng, var.robot_timing, robot=True))


# --------------------------------------------------------------------------- composite paths

class PolylinePath:
    """A fixed polyline traversed with a minimum-jerk time law over its arc length.

    Args:
        points: (K, 3) world points, in [m].
        duration: traversal time, in [s].
    """

    def __init__(self, points, duration: float) -> None:
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2 or duration <= 0:
            raise ParameterError("PolylinePath: needs (K, 3) points with K >= 2 and a positive duration")
        self._pts = pts
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        self.duration = float(duration)
        self.events: dict[str, float] = {}

    @property
    def length(self) -> float:
        """Arc length, in [m]."""
        return float(self._s[-1])

    def sample(self, t) -> np.ndarray:
        u = np.clip(np.asarray(t, dtype=np.float64) / self.duration, 0.0, 1.0)
        s = (10 * u**3 - 15 * u**4 + 6 * u**5) * self._s[-1]
        return np.stack([np.interp(s, self._s, self._pts[:, d]) for d in range(3)], axis=1)


class ChainPath:
    """Paths played one after the other (each must start where the previous one ends)."""

    def __init__(self, parts: Sequence) -> None:
        self.parts = list(parts)
        self._t0 = np.concatenate([[0.0], np.cumsum([p.duration for p in self.parts])])
        self.duration = float(self._t0[-1])
        self.events: dict[str, float] = {}
        for p, t0 in zip(self.parts, self._t0, strict=False):
            for k, v in p.events.items():
                self.events[k] = float(t0 + v)

    def sample(self, t) -> np.ndarray:
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        out = np.empty((t.size, 3))
        idx = np.clip(np.searchsorted(self._t0, t, side="right") - 1, 0, len(self.parts) - 1)
        for i, p in enumerate(self.parts):
            m = idx == i
            if m.any():
                out[m] = p.sample(t[m] - self._t0[i])
        return out

    def fractions(self) -> dict[str, float]:
        """Event times as fractions of the duration."""
        return {k: v / self.duration for k, v in self.events.items()}


# --------------------------------------------------------------------------- recording

def carried(path, start: str, end: str, rate: float = MOCAP_RATE) -> np.ndarray:
    """(K, 3) samples of ``path`` between its events ``start`` and ``end`` (a carry), in [m]."""
    t0, t1 = path.events[start], path.events[end]
    return path.sample(np.linspace(t0, t1, max(int((t1 - t0) * rate), 2)))


def record(path: MinJerkPath, rng: np.random.Generator | None, var: Variability,
           steps: int = DEFAULT_STEPS, noise: float | None = None) -> np.ndarray:
    """Sample ``path`` at the mocap rate, add marker noise (if ``rng``), resample to ``steps``.

    ``noise`` is the std in [m] (default ``var.noise``).

    Returns:
        (steps, 3) time-normalised trajectory, in [m].
    """
    n = max(int(round(path.duration * var.rate)) + 1, 2)
    x = path.sample(np.linspace(0.0, path.duration, n))
    sigma = var.noise if noise is None else noise
    if rng is not None and sigma > 0:
        x = x + rng.normal(0.0, sigma, x.shape)
    return resample(x, steps)


def record_robot(path, rng: np.random.Generator, var: Variability, steps: int = DEFAULT_STEPS) -> np.ndarray:
    """The demonstrated robot movement: :func:`record` with ``var.robot_noise`` (no draw when 0)."""
    return record(path, rng if var.robot_noise > 0 else None, var, steps, noise=var.robot_noise)


def gripper_schedule(close: float, open_: float | None, steps: int = DEFAULT_STEPS) -> np.ndarray:
    """(steps,) gripper command: 1 from fraction ``close`` until ``open_`` (or the end), else 0."""
    s = np.linspace(0.0, 1.0, steps)
    g = (s >= close - 1e-9).astype(np.float64)
    if open_ is not None:
        g[s >= open_ - 1e-9] = 0.0
    return g


def step_of(fraction: float, steps: int = DEFAULT_STEPS) -> int:
    """The normalised step index nearest a time fraction."""
    return int(np.clip(round(fraction * (steps - 1)), 0, steps - 1))


def merge_events(human_events: dict[str, float], robot_events: dict[str, float]) -> dict[str, float]:
    """The ``meta["events"]`` of a demonstration: the ``human_*`` fractions of the human path's
    events and the ``robot_*`` fractions of the robot path's (``MinJerkPath.fractions``)."""
    events = {key: val for key, val in human_events.items() if key.startswith("human_")}
    events.update({key: val for key, val in robot_events.items() if key.startswith("robot_")})
    return events


def bulge_point(a, b, frac: float, up: float, bulge: float) -> np.ndarray:
    """A via-point between ``a`` and ``b`` at ``frac`` of the way, raised by ``up``, pushed sideways by ``bulge``.

    The sideways direction is horizontal and perpendicular to ``b - a``; in [m].
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = b - a
    h = np.hypot(d[0], d[1])
    side = np.array([-d[1], d[0], 0.0]) / h if h > 1e-9 else np.zeros(3)
    p = a + frac * d + side * bulge
    p[2] = max(a[2], b[2]) + up
    return p


# --------------------------------------------------------------------------- validity

def smooth_window(steps: int, window: Sequence[float]) -> np.ndarray:
    """(steps,) weight: 0 before ``a0``, min-jerk ramp to 1 at ``a1``, 1 until ``b0``, ramp to 0 at ``b1``.

    ``window`` = (a0, a1, b0, b1) as fractions of the movement; ``b0 = b1 = 1``
    keeps the weight 1 to the end.
    """
    a0, a1, b0, b1 = (float(w) for w in window)
    s = np.linspace(0.0, 1.0, steps)

    def ramp(x0, x1):
        if x1 <= x0:
            return (s >= x0).astype(np.float64)
        u = np.clip((s - x0) / (x1 - x0), 0.0, 1.0)
        return 10 * u**3 - 15 * u**4 + 6 * u**5

    w = ramp(a0, a1)
    if b0 < 1.0:
        w = w * (1.0 - ramp(b0, b1))
    return w


def shift_robot(robot: np.ndarray, window: Sequence[float], distance: float,
                rng: np.random.Generator | None = None, *, direction=None) -> tuple[np.ndarray, np.ndarray]:
    """The robot trajectory moved by ``distance`` [m] horizontally around the task point.

    The direction is random (uniform angle from ``rng``) unless ``direction``
    (a horizontal (2,) or (3,) vector) is given. The shift is blended in and
    out smoothly over ``window`` (see :func:`smooth_window`), so the robot
    still picks its own cup and the movement stays executable. Returns the
    shifted (T, 3) trajectory and the (3,) shift vector.
    """
    robot = np.asarray(robot, dtype=np.float64)
    if direction is None:
        if rng is None:
            raise ParameterError("shift_robot: pass rng (a numpy Generator) or an explicit direction")
        phi = rng.uniform(0.0, 2.0 * np.pi)
        u = np.array([np.cos(phi), np.sin(phi), 0.0])
    else:
        u = np.zeros(3)
        u[:2] = np.asarray(direction, dtype=np.float64).reshape(-1)[:2]
        n = float(np.linalg.norm(u))
        if not np.isfinite(n) or n < 1e-12:
            raise ParameterError(f"shift_robot: direction must be a non-zero horizontal vector, got {direction!r}")
        u /= n
    vec = distance * u
    w = smooth_window(robot.shape[0], window)
    return robot + w[:, None] * vec, vec


# --------------------------------------------------------------------------- execution

def execute_trajectory(task, demo, robot, gripper, seed: int = 0, video: str | None = None,
                       *, settle_s: float = 1.0, compensate_in_hand: bool = False):
    """Play a (T, 3) robot trajectory and (T,) gripper schedule in the scene of ``demo``.

    The scene holds the demonstration's objects at their start poses, the
    human replay puts them where the human put them, then the Jaco tracks
    ``robot`` (the task's tracked point: held cup centre or pen tip) over the
    demonstration's robot duration, and the task's predicates score it.

    Args:
        task: a :class:`scenarios.tasks.base.Task`.
        demo: the demonstration whose scene is used.
        robot: (T, 3) world trajectory, in [m] (any T >= 2).
        gripper: (T,) gripper command in [0, 1].
        seed: seed of any random draw of the episode (the physics itself is
            deterministic); recorded in the result's ``info``.
        video: optional MP4 path to render the episode to.
        settle_s: settling time between the human and the robot, in [s].
        compensate_in_hand: declared controller option (see sim.types.RobotPlan).

    Returns:
        sim.types.EpisodeResult.
    """
    from sim.episode import run_episode  # the simulator is imported only when used

    plan = task.robot_plan(robot, gripper, demo)
    if compensate_in_hand:
        from dataclasses import replace

        plan = replace(plan, compensate_in_hand=True)
    observers: list = []
    video_obs = None
    if video is not None:
        from sim.render import VideoObserver

        video_obs = VideoObserver(video, polylines={"planned": np.asarray(plan.points)})
        observers.append((video_obs, video_obs.hz))
    try:
        res = run_episode(task.scene(demo), human=task.human_replay(demo), plan=plan,
                          predicates=task.predicates(demo), settle_s=settle_s, observers=tuple(observers))
    finally:
        if video_obs is not None:
            video_obs.close()
    res.info.setdefault("seed", int(seed))
    return res

