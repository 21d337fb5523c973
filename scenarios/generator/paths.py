"""Paths: minimum-jerk segments through via-points, fixed polylines, chains of paths.

* :class:`Via` and :class:`MinJerkPath`: a path through via-points made of
  quintic (minimum-jerk) segments with continuous velocity and zero
  acceleration at every via-point, optional stops and dwells (grasp, release).
* :class:`PolylinePath`, :class:`ChainPath`: a fixed polyline (the signature)
  on a min-jerk time law, and paths played one after the other.
* :func:`min_jerk`: the minimum-jerk time law ``10 s^3 - 15 s^4 + 6 s^5``.
* :func:`bulge_point`: a raised, sideways-pushed via-point between two points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.minjerk import min_jerk
from tpinfer import ParameterError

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
    h5 = min_jerk(s)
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

    def sample(self, t) -> np.ndarray:
        u = np.clip(np.asarray(t, dtype=np.float64) / self.duration, 0.0, 1.0)
        s = min_jerk(u) * self._s[-1]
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
