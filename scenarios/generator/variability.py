"""Recording a demonstration: the human variability, the mocap sampling, gripper schedules, events.

* :class:`Variability`: the human variability the thesis names as the cause of
  its failures (§6.1.1, §6.5): vertical overshoot when a light cup is lifted,
  longer/shorter and more/less curved paths (short curvy ones for near
  placements), occasional much bigger movements, speed spread, ~1 mm marker
  noise, the 120 Hz OptiTrack sampling; :class:`Style` one demonstration's draw.
* :func:`human_path`, :func:`robot_path`: a movement with its own rhythm.
* :func:`record`: sample a path at the mocap rate, add marker noise, resample to
  ``T = 200`` time-normalised steps (tpinfer.resample).
* :func:`shift_robot`: the oracle moved by a distance at the task point (the
  validity check: the shifted oracle must fail).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scenarios.generator.paths import MinJerkPath, Via
from tpinfer import DEFAULT_STEPS, ParameterError, resample

#: Mocap sampling rate of the thesis' OptiTrack recordings, in [Hz].
MOCAP_RATE = 120.0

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
        dropout: fraction of the human marker's mocap samples lost in occlusion gaps (then
            interpolated linearly, as a mocap pipeline fills short gaps); 0 by default.
        dropout_gap_s: mean length of one gap, in [s] (each gap 0.5-1.5 times it).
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
    dropout: float = 0.0
    dropout_gap_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("overshoot", "heavy_overshoot", "lift", "curvature", "near_distance", "near_curvature",
                     "big_move_scale", "speed_spread", "robot_spread", "start_jitter", "noise", "robot_noise",
                     "timing", "robot_timing"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ParameterError(f"Variability.{name} must be a finite number >= 0, got {v}")
        if not 0.0 <= self.big_move_prob <= 1.0:
            raise ParameterError(f"Variability.big_move_prob must lie in [0, 1], got {self.big_move_prob}")
        if not (0.0 <= self.dropout < 0.9 and np.isfinite(self.dropout_gap_s) and self.dropout_gap_s > 0):
            raise ParameterError("Variability: dropout must lie in [0, 0.9) and dropout_gap_s be > 0 [s], got "
                                 f"{self.dropout}, {self.dropout_gap_s}")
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
    if rng is not None and var.dropout > 0 and noise is None:
        x = drop_and_fill(x, rng, var.dropout, max(1, round(var.dropout_gap_s * var.rate)))
    return resample(x, steps)


def drop_and_fill(x: np.ndarray, rng: np.random.Generator, fraction: float, gap: int) -> np.ndarray:
    """``x`` (K, 3) with about ``fraction`` of its samples lost in gaps of 0.5-1.5 x ``gap`` samples,
    filled by linear interpolation (the first and the last sample are kept)."""
    k = x.shape[0]
    lost = np.zeros(k, dtype=bool)
    target = int(round(fraction * (k - 2)))
    while lost.sum() < target:
        length = max(1, int(round(gap * rng.uniform(0.5, 1.5))))
        start = int(rng.integers(1, max(2, k - 1 - length)))
        lost[start:min(start + length, k - 1)] = True
    if not lost.any():
        return x
    keep = np.flatnonzero(~lost)
    idx = np.arange(k)
    return np.stack([np.interp(idx, keep, x[keep, d]) for d in range(x.shape[1])], axis=1)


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
