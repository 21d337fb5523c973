"""Speed and separation monitoring's reaction: the plan slowed so that the robot keeps its separation.

A cobot under speed and separation monitoring (ISO/TS 15066, 5.5.4) watches
the human and, when the separation falls toward the protective distance,
slows down or stops; at rest it may be approached. :class:`SeparationSpeedScaling`
is that reaction for the episode's controller (``Episode.speed_scaling``): every
control step, from the safety monitor's last sample (the human's *current*
parts and speeds, as a sensor sees them; never the replay's future), the
largest robot speed that keeps every near pair at

    d - buffer >= v_h (T_r + T_s) + v (T_r + T_s / 2) + C

(:class:`sim.safety.SeparationPolicy`: the same terms as the predicate), i.e.
``v_allowed = min over pairs (d - buffer - C - v_h (T_r + T_s)) / (T_r + T_s / 2)``.
The plan's progress rate is ``min(1, v_allowed / v_plan)`` (``v_plan`` the tracked
site's planned speed at that step): the robot follows the same path, later. In
a handover's exchange zone (``sim.handover``) it does not act: the robot meets
the human there on purpose. After ``max_slowdown_s`` of lost time in one plan it
stops acting (the robot goes on, and the predicate judges), so a human who
never leaves cannot hold the robot forever.
"""

from __future__ import annotations

import math
from typing import Any

from sim.safety import SeparationPolicy

#: Distance kept beyond the protective distance, in [m] (one control step of a fast approach, and more).
BUFFER_M = 0.02
#: Lost time after which one plan is no longer slowed, in [s].
MAX_SLOWDOWN_S = 10.0
#: The fastest robot speed the safety monitor looks ahead for, in [m/s] (plans stay below the training's
#: peak speed, about 0.4 m/s: ``scenarios.episode.plan.speed_limited``).
LOOKAHEAD_SPEED = 1.0


class SeparationSpeedScaling:
    """The plan's progress rate that keeps the protective separation (module docstring).

    Args:
        monitor: the episode's :class:`sim.safety.HumanProximityMonitor` (its ``near`` pairs).
        policy: the separation's parameters (the monitor's by default).
        buffer_m: distance kept beyond the protective distance, in [m].
        max_slowdown_s: lost time after which a plan is no longer slowed, in [s].
    """

    def __init__(self, monitor: Any, policy: SeparationPolicy | None = None, *, buffer_m: float = BUFFER_M,
                 max_slowdown_s: float = MAX_SLOWDOWN_S) -> None:
        self.monitor = monitor
        self.policy = policy or monitor.policy
        self.buffer_m = float(buffer_m)
        self.max_slowdown_s = float(max_slowdown_s)
        monitor.lookahead_speed = max(getattr(monitor, "lookahead_speed", 0.0), LOOKAHEAD_SPEED)
        self.lost_s = 0.0  # of the current plan, in [s]

    def allowed_speed(self) -> float:
        """The largest robot speed that keeps the separation now, in [m/s] (inf: nothing near)."""
        if self.monitor.exchanging or not self.monitor.near:
            return math.inf
        p = self.policy
        tr, ts = p.reaction_time_s, p.stopping_time_s
        per_speed = tr + 0.5 * ts  # protective distance per robot speed, in [s]
        best = math.inf
        for dist, v_h in self.monitor.near:
            vh = v_h if p.human_speed_mps is None else p.human_speed_mps
            room = dist - self.buffer_m - p.margin_m - vh * (tr + ts)  # what the robot's own terms may use, in [m]
            best = min(best, room / per_speed if per_speed > 0 else (math.inf if room >= 0 else 0.0))
        return max(best, 0.0)

    def rate(self, v_plan: float, dt: float) -> float:
        """Progress of the plan this control step, in [0, 1] plan steps, for a planned speed ``v_plan`` [m/s]."""
        if self.lost_s >= self.max_slowdown_s:
            return 1.0
        allowed = self.allowed_speed()
        r = 1.0 if v_plan <= allowed else max(0.0, allowed / v_plan)
        self.lost_s += (1.0 - r) * dt
        return r


__all__ = ["BUFFER_M", "LOOKAHEAD_SPEED", "MAX_SLOWDOWN_S", "SeparationSpeedScaling"]
