"""Table layouts drawn from a distribution: seats on the table's edges, the cup spots, the placement region.

Geometry only: a drawn :class:`scenarios.layout.setups.Setup` is a candidate. Whether a task can be done
on it (its demonstrations generate: :mod:`scenarios.layout.feasibility`) and whether it can judge a method
(the oracle succeeds, the shifted oracle fails) is decided by the filter of the sweep wing
(:mod:`scenarios.sweep.layouts`), which draws candidates until enough are kept.

The distribution (:class:`LayoutDistribution`, every length in [m], every angle in [rad]; the table is
``TABLE_SIZE`` = 1.4 x 0.7 m, world origin under its centre, x along its length):

1. The seats' pairing of edges, with probabilities ``pairing_weights``: ``facing`` (the two long sides
   ``y-`` / ``y+``, one each, as the thesis' positions 1-3), ``corner`` (one on a long side, one on a short
   end ``x-`` / ``x+``, either way round, as positions 4-5) or ``same side`` (both on one long side, which
   no default layout has); the edges uniform among those of the pairing. On its edge a seat is uniform
   along the edge, at least a corner margin from either corner (``human_corner_margin``,
   ``robot_corner_margin``), facing the table (the inward normal) turned by ``U(-yaw_spread, yaw_spread)``.
   The seats are kept when the human's table edge point and the Jaco base lie ``seat_distance`` apart
   (the lower bound leaves room for the person and the arm side by side, the upper one a workspace both
   reach), else drawn again on the same edges. Two pairings are left out: both on one short end (0.7 m
   leaves at most 0.35 m between them) and opposite short ends (1.4 m apart, beyond both reaches); the
   other twelve (human edge, robot edge) pairs all occur.
2. The placement region (the centre of the 3 x 3 grid of :func:`scenarios.layout.setups.placements`, in
   the human frame): depth and lateral uniform in ``region_depth`` x ``region_lateral``, kept when every
   grid cell (spacing ``spacing``, jitter ``jitter`` included) is within the Jaco's target reach
   (:data:`~scenarios.layout.feasibility.REACH_TARGET`) and the human's
   (:data:`~scenarios.layout.feasibility.HUMAN_REACH`), each less ``reach_margin``, and on the table
   ``table_margin`` inside its edges: the region lies between the two, where both reach.
3. The robot's own cup spot (robot frame): at ``robot_cup_distance`` from the base, at a bearing in
   ``robot_cup_bearing`` from the robot's x axis, on the table, ``clearance`` from every grid cell.
4. The human's cup start spots stay where the human keeps them in the thesis' layouts (``human_cups``,
   the human frame; :class:`scenarios.layout.setups.Setup`'s), kept when on the table and ``clearance``
   from every grid cell, the robot's cup spot and each other. The objects' start spots are not frames a
   method is given, so a spot moved between layouts would be a nuisance no method could see (measured,
   no physics: Drink, seed 102, layout 2 held out, the cup's placement inferred 29 mm off with drawn
   start spots and 11 mm with these).

A step that finds nothing in ``step_tries`` draws starts the layout again from the seats (on the edges
drawn). Every number is drawn from the ``numpy.random.Generator`` passed in, in a fixed order, and rounded
to 0.1 mm / 0.1 mrad (the file a layout is written to holds exactly the layout drawn): one seed, the same
layouts, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios.layout.feasibility import HUMAN_REACH, REACH_TARGET
from scenarios.layout.setups import TABLE_SIZE, Setup
from tpinfer import ParameterError, TPInferError

_HX, _HY = 0.5 * TABLE_SIZE[0], 0.5 * TABLE_SIZE[1]


@dataclass(frozen=True)
class Edge:
    """One edge of the table: its name, its kind, where it lies and which way is into the table.

    A point on the edge is ``centre + s * along`` for ``s`` in ``(-half_length, half_length)`` [m];
    ``inward`` is the heading of a seat facing the table, in [rad].
    """

    name: str
    kind: str
    centre: tuple[float, float]
    along: tuple[float, float]
    half_length: float
    inward: float

    def point(self, s: float) -> np.ndarray:
        """World (x, y) of the point ``s`` [m] along the edge from its centre."""
        return np.asarray(self.centre) + s * np.asarray(self.along)


#: The four edges: the long sides at y = -0.35 / +0.35 m and the short ends at x = -0.7 / +0.7 m.
EDGES: tuple[Edge, ...] = (
    Edge("y-", "long", (0.0, -_HY), (1.0, 0.0), _HX, 0.5 * np.pi),
    Edge("y+", "long", (0.0, _HY), (1.0, 0.0), _HX, -0.5 * np.pi),
    Edge("x-", "short", (-_HX, 0.0), (0.0, 1.0), _HY, 0.0),
    Edge("x+", "short", (_HX, 0.0), (0.0, 1.0), _HY, np.pi),
)


#: The pairings of the seats' edges (module docstring, step 1).
PAIRINGS: tuple[str, ...] = ("facing", "corner", "same side")


class LayoutSamplerError(TPInferError, ValueError):
    """The layout distribution's parameters are inconsistent, or leave no layout to draw."""


@dataclass(frozen=True)
class LayoutDistribution:
    """The parameters of the layout distribution (module docstring): lengths in [m], angles in [rad].

    Attributes:
        pairing_weights: probabilities of the pairings ``facing``, ``corner``, ``same side`` (:data:`PAIRINGS`).
        human_corner_margin: the human's seat (table edge point) at least this far from a corner along its
            edge: half a seated adult's shoulder width (0.2 m) and elbow room.
        robot_corner_margin: the Jaco base at least this far from a corner: its mount's half width and a clamp.
        human_yaw_spread, robot_yaw_spread: a seat faces the table's inward normal turned by U(-s, s).
        seat_distance: (least, most) distance between the human's table edge point and the Jaco base.
        region_depth, region_lateral: the ranges of the placement region's centre in the human frame
            (depth into the table, lateral to the human's left).
        spacing, jitter: the grid's spacing (depth, lateral) and each placement's jitter (the
            :class:`~scenarios.layout.setups.Setup` defaults, as in the thesis' layouts).
        reach_margin: every grid cell at least this far inside the Jaco's target reach band and the human's
            reach (a placement's own jitter is counted besides).
        robot_cup_distance: range of the robot's cup spot's distance from the base.
        robot_cup_bearing: range of its bearing from the robot's x axis (0 straight ahead, + to its left).
        human_cups: the human's cup start spots, (depth, lateral) in the human frame (the thesis'
            layouts'; the first at the human's right, the second at the left).
        clearance: least distance between a cup spot and a grid cell or another spot (two tapered cups'
            radii, 7 cm, a placement's jitter and room for a hand).
        table_margin: spots and grid cells at least this far inside the table's edges.
        step_tries: draws of steps 2-4 before a layout starts again from the seats.
        max_tries: seat pairs drawn for one layout before :class:`LayoutSamplerError`.
    """

    pairing_weights: tuple[float, float, float] = (0.4, 0.4, 0.2)
    human_corner_margin: float = 0.25
    robot_corner_margin: float = 0.10
    human_yaw_spread: float = 0.15
    robot_yaw_spread: float = 0.15
    seat_distance: tuple[float, float] = (0.45, 0.95)
    region_depth: tuple[float, float] = (0.16, 0.42)
    region_lateral: tuple[float, float] = (-0.25, 0.25)
    spacing: tuple[float, float] = (0.07, 0.09)
    jitter: float = 0.01
    reach_margin: float = 0.02
    robot_cup_distance: tuple[float, float] = (0.32, 0.45)
    robot_cup_bearing: tuple[float, float] = (-1.3, 1.3)
    human_cups: tuple[tuple[float, float], ...] = ((0.09, -0.22), (0.09, 0.22))
    clearance: float = 0.13
    table_margin: float = 0.05
    step_tries: int = 50
    max_tries: int = 10_000

    def __post_init__(self) -> None:
        for name in ("seat_distance", "region_depth", "region_lateral", "robot_cup_distance", "robot_cup_bearing"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
                raise LayoutSamplerError(f"LayoutDistribution.{name} = {(lo, hi)!r}: give (low, high) with low <= high")
        for name, edge_half in (("human_corner_margin", _HY), ("robot_corner_margin", _HY)):
            m = getattr(self, name)
            if not (0.0 <= m < edge_half):
                raise LayoutSamplerError(f"LayoutDistribution.{name} = {m!r}: give a margin in [0, {edge_half}) m "
                                         "(a seat must fit on the short ends)")
        w = np.asarray(self.pairing_weights, dtype=np.float64)
        if w.shape != (len(PAIRINGS),) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1):
            raise LayoutSamplerError(f"LayoutDistribution.pairing_weights = {self.pairing_weights!r}: give "
                                     f"{len(PAIRINGS)} probabilities ({', '.join(PAIRINGS)}) that sum to 1")
        if self.step_tries < 1 or self.max_tries < 1:
            raise LayoutSamplerError("LayoutDistribution: step_tries and max_tries must be at least 1")

    def seat_range(self, edge: Edge, who: str) -> float:
        """Half the range along ``edge`` where the seat of ``who`` (``human`` / ``robot``) may be, in [m]."""
        margin = self.human_corner_margin if who == "human" else self.robot_corner_margin
        return edge.half_length - margin

    def describe(self) -> list[str]:
        """One line a parameter, with its unit."""
        def fmt(k, v):
            if isinstance(v, tuple) and len(v) == len(PAIRINGS):
                return ", ".join(f"{k} {p:g}" for k, p in zip(PAIRINGS, v, strict=True))
            if isinstance(v, tuple):
                return f"({v[0]:g}, {v[1]:g})" if k == "spacing" else f"{v[0]:g} .. {v[1]:g}"
            return f"{v:g}"
        unit = {"pairing_weights": "", "human_yaw_spread": "rad", "robot_yaw_spread": "rad", "robot_cup_bearing": "rad",
                "step_tries": "", "max_tries": ""}
        return [f"{k} = {fmt(k, getattr(self, k))} {unit.get(k, 'm')}".rstrip() for k in self.__dataclass_fields__]


#: The distribution every drawn layout of the project comes from.
DEFAULT_DISTRIBUTION = LayoutDistribution()


def _wrap(a: float) -> float:
    return float(np.arctan2(np.sin(a), np.cos(a)))


def _rot(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _on_table(xy: np.ndarray, margin: float) -> bool:
    xy = np.atleast_2d(xy)
    return bool(np.all(np.abs(xy[:, 0]) <= _HX - margin) and np.all(np.abs(xy[:, 1]) <= _HY - margin))


def _grid(region: np.ndarray, spacing: tuple[float, float]) -> np.ndarray:
    """The nine nominal grid cells (9, 2) around ``region`` in the frame the region is given in."""
    rows, cols = np.meshgrid([-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], indexing="ij")
    return region + np.stack([rows.ravel() * spacing[0], cols.ravel() * spacing[1]], axis=1)


def seat_edge(xy) -> Edge:
    """The edge of the table a seat at world ``xy`` lies on (the nearest one)."""
    x, y = float(xy[0]), float(xy[1])
    d = [abs(y + _HY), abs(y - _HY), abs(x + _HX), abs(x - _HX)]
    return EDGES[int(np.argmin(d))]


def draw_setup(rng: np.random.Generator, dist: LayoutDistribution = DEFAULT_DISTRIBUTION, *,
               name: str = "drawn layout") -> Setup:
    """One layout drawn from ``dist`` (module docstring) with the numbers of ``rng``.

    Raises:
        ParameterError: ``rng`` is not a :class:`numpy.random.Generator`.
        LayoutSamplerError: no layout satisfies ``dist`` within ``dist.max_tries`` seat pairs.
    """
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(f"draw_setup: rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
                             f"got {type(rng).__name__}")
    pairing = PAIRINGS[int(rng.choice(len(PAIRINGS), p=np.asarray(dist.pairing_weights)))]
    long_, short = [e for e in EDGES if e.kind == "long"], [e for e in EDGES if e.kind == "short"]
    if pairing == "corner":
        he = EDGES[int(rng.integers(len(EDGES)))]
        others = short if he.kind == "long" else long_
        re = others[int(rng.integers(len(others)))]
    else:
        i = int(rng.integers(len(long_)))
        he, re = long_[i], long_[i] if pairing == "same side" else long_[1 - i]
    for _ in range(dist.max_tries):
        setup = _try_layout(rng, dist, name, he, re)
        if setup is not None:
            return setup
    raise LayoutSamplerError(f"no layout satisfies the distribution in {dist.max_tries} seat pairs: widen "
                             "seat_distance, the region's ranges or the reach margins")


def draw_setups(n: int, rng: np.random.Generator, dist: LayoutDistribution = DEFAULT_DISTRIBUTION, *,
                prefix: str = "drawn") -> tuple[Setup, ...]:
    """``n`` layouts drawn one after the other from ``rng``, named ``"{prefix} 1"`` .. ``"{prefix} n"``."""
    return tuple(draw_setup(rng, dist, name=f"{prefix} {i}") for i in range(1, int(n) + 1))


def _try_layout(rng: np.random.Generator, dist: LayoutDistribution, name: str, he: Edge, re: Edge) -> Setup | None:
    """Steps 1-4 once, the seats on edges ``he`` (human) and ``re`` (robot); None when a step finds nothing."""
    # 1. the seats
    h_s = rng.uniform(-1.0, 1.0) * dist.seat_range(he, "human")
    h_yaw = he.inward + rng.uniform(-dist.human_yaw_spread, dist.human_yaw_spread)
    r_s = rng.uniform(-1.0, 1.0) * dist.seat_range(re, "robot")
    r_yaw = re.inward + rng.uniform(-dist.robot_yaw_spread, dist.robot_yaw_spread)
    h_xy, r_xy = np.round(he.point(h_s), 4), np.round(re.point(r_s), 4)
    h_yaw, r_yaw = round(_wrap(h_yaw), 4), round(_wrap(r_yaw), 4)
    gap = float(np.hypot(*(h_xy - r_xy)))
    if not dist.seat_distance[0] <= gap <= dist.seat_distance[1]:
        return None
    hR, rR = _rot(h_yaw), _rot(r_yaw)

    def world_h(local: np.ndarray) -> np.ndarray:
        return np.atleast_2d(local) @ hR.T + h_xy

    # 2. the placement region: every cell where both reach, on the table
    slack = float(np.hypot(dist.jitter, dist.jitter)) + dist.reach_margin
    cells_w = None
    for _ in range(dist.step_tries):
        region = np.round([rng.uniform(*dist.region_depth), rng.uniform(*dist.region_lateral)], 4)
        cells_w = world_h(_grid(region, dist.spacing))
        to_base = np.hypot(*(cells_w - r_xy).T)
        to_human = np.hypot(*(cells_w - h_xy).T)
        if (to_base.min() >= REACH_TARGET[0] + slack and to_base.max() <= REACH_TARGET[1] - slack
                and to_human.max() <= HUMAN_REACH - slack and _on_table(cells_w, dist.table_margin)):
            break
    else:
        return None

    def clear(xy: np.ndarray, others: list[np.ndarray]) -> bool:
        pts = np.vstack([cells_w, *others]) if others else cells_w
        return bool(np.hypot(*(pts - xy).T).min() >= dist.clearance) and _on_table(xy, dist.table_margin)

    # 3. the robot's own cup spot (robot frame)
    for _ in range(dist.step_tries):
        d, b = rng.uniform(*dist.robot_cup_distance), rng.uniform(*dist.robot_cup_bearing)
        cup = np.round([d * np.cos(b), d * np.sin(b)], 4)
        cup_w = rR @ cup + r_xy
        if clear(cup_w, []):
            break
    else:
        return None

    # 4. the human's cup start spots: where the human keeps them in every thesis layout (their frame)
    spots = [np.asarray(spot, dtype=np.float64) for spot in dist.human_cups]
    spots_w = [cup_w]
    for spot in spots:
        spot_w = world_h(spot)[0]
        if not clear(spot_w, spots_w):
            return None
        spots_w.append(spot_w)

    return Setup(name, human_xy=(float(h_xy[0]), float(h_xy[1])), human_yaw=float(h_yaw),
                 robot_xy=(float(r_xy[0]), float(r_xy[1])), robot_yaw=float(r_yaw),
                 region=(float(region[0]), float(region[1])), spacing=tuple(map(float, dist.spacing)),
                 jitter=float(dist.jitter), robot_cup=(float(cup[0]), float(cup[1])),
                 human_cups=tuple((float(s[0]), float(s[1])) for s in spots))


def describe_setup(setup: Setup) -> str:
    """One line: the two seats (edge, world point [m], heading [deg]) and the robot's cup spot (robot frame)."""
    he, re = seat_edge(setup.human_xy), seat_edge(setup.robot_xy)
    return (f"human {he.kind} {he.name} ({setup.human_xy[0]:+.3f}, {setup.human_xy[1]:+.3f}) "
            f"{np.degrees(setup.human_yaw):+6.1f} deg  robot {re.kind} {re.name} ({setup.robot_xy[0]:+.3f}, "
            f"{setup.robot_xy[1]:+.3f}) {np.degrees(setup.robot_yaw):+6.1f} deg  cup spot ({setup.robot_cup[0]:.3f}, "
            f"{setup.robot_cup[1]:+.3f}) [robot frame]  region ({setup.region[0]:.3f}, {setup.region[1]:+.3f}) "
            "[human frame]")


__all__ = ["DEFAULT_DISTRIBUTION", "EDGES", "PAIRINGS", "Edge", "LayoutDistribution", "LayoutSamplerError",
           "describe_setup", "draw_setup", "draw_setups", "seat_edge"]
