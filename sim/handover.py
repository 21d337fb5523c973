"""The handover's release rule: the human lets go when the robot's grasp holds the offered object.

A :class:`~sim.types.Handover` replay pauses with the object held out
(:class:`sim.human.HumanPlayer`). :class:`HandoverRule` runs every control step
of the episode (``Episode._advance``) while the human holds it:

* **release** (the declared rule): when all three fingers touch the object and
  the gripper is commanded closed for ``release_after_s`` on end, the human lets
  go (the weld is switched off) and the replay goes on (the withdrawal);
* **contact at the exchange**: the first robot geom other than a finger that
  touches the object while the human holds it is recorded (a handover in which
  the palm or the wrist bumps the cup is not a clean exchange);
* **the exchange zone**: while the robot's grasp point is within
  ``exchange_radius`` of the human's grip, :mod:`sim.safety` does not require the
  separation (robot and human meet on purpose), and the offered object counts on
  neither side while the human holds it (the robot must touch it); touching any
  human part still fails the episode.

Its results go to the episode's ``info``: ``handover_s`` (the release, in [s] of
the episode, or None), ``handover_foreign_contact`` (``"<geom> at t=..s"`` or None).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.predicates import fingers_touching
from sim.scene import GRASP_SITE

#: Fingers of the Jaco hand: all must touch the object for the human to let go.
FINGERS = 3


class HandoverRule:
    """The release rule and the exchange zone of one handover (module docstring).

    Args:
        ep: the :class:`sim.episode.Episode`.
        player: its :class:`sim.human.HumanPlayer`, whose replay has a ``handover``.
    """

    def __init__(self, ep: Any, player: Any) -> None:
        self.ep, self.player = ep, player
        self.spec = player.handover
        m = ep.model
        self._obj_geoms = frozenset(int(g) for g in ep.geom_ids(self.spec.obj))
        self._others = frozenset(int(g) for g in ep.robot_geom_ids if g not in ep.finger_geom_ids
                                 and (m.geom_contype[g] or m.geom_conaffinity[g]))
        self._need = max(1, round(self.spec.release_after_s / ep.control_dt))
        self._count = 0
        self._grasp = m.site(GRASP_SITE).id
        self.released_s: float | None = None
        self.foreign_contact: str | None = None

    @property
    def pending(self) -> bool:
        """Whether the human still holds the object (the release has not happened)."""
        return self.released_s is None and bool(self.ep.data.eq_active[self.player.handover_eq])

    @property
    def exempt(self) -> frozenset[str]:
        """The objects on neither side of the safety monitor now: the offered one while the human holds it
        and, after the release, while the robot's grasp is still in the exchange zone (the cup leaves the
        human's palm then)."""
        return frozenset({self.spec.obj}) if self.pending or self.exchanging else frozenset()

    @property
    def exchanging(self) -> bool:
        """Whether the robot's grasp point is in the exchange zone around the human's grip now."""
        d = self.ep.data
        grip = d.mocap_pos[self.player.mocap] - np.array([0.0, 0.0, self.player.body.grip_drop])
        return float(np.linalg.norm(d.site_xpos[self._grasp] - grip)) < self.spec.exchange_radius

    def update(self) -> None:
        """One control step: count the grasp, let go when it held long enough, note foreign contacts."""
        if not self.pending:
            return
        ep = self.ep
        if self.foreign_contact is None:
            self._check_contacts()
        if ep.gripper_closed and fingers_touching(ep, self.spec.obj) >= FINGERS:
            self._count += 1
        else:
            self._count = 0
        if self._count >= self._need:
            self.player.release()
            self.released_s = float(ep.data.time)
            ep.info["handover_s"] = self.released_s

    def _check_contacts(self) -> None:
        d, m = self.ep.data, self.ep.model
        for i in range(int(d.ncon)):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            other = g2 if g1 in self._obj_geoms else g1 if g2 in self._obj_geoms else None
            if other is not None and other in self._others:
                self.foreign_contact = f"{m.geom(other).name or other} at t={float(d.time):.2f}s"
                self.ep.info["handover_foreign_contact"] = self.foreign_contact
                return


__all__ = ["FINGERS", "HandoverRule"]
