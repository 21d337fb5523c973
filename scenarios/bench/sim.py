"""Bench part of the simulator: physics step, a whole cup-pile episode against bare physics, rendering.

The episode is a cup pile: the human carries a cup across the table and puts
it down, the Jaco picks its own cup and stacks it on the human's (real finger
contacts), then everything settles. Its wall time (scene build included) is
compared with the same number of bare ``mj_step`` calls on the same model,
fed the controls, mocap poses and weld switches the episode logged at every
control step, so the baseline does the same physics work (contacts, grasp)
without the controller. Figures are medians of a few runs, ratios taken in
the same run.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from sim import predicates as P
from sim import scene as S
from sim.episode import Episode, execute_plan
from sim.robot import pick_place_plan
from sim.types import Carry, HumanReplay, ObjectSpec, RobotPlan, SceneSpec

BASE = (0.0, -0.30, 0.75)
YAW = math.pi / 2
CUP_CENTRE = np.array([0.0, 0.0, 0.045])
HUMAN_START = np.array([-0.30, 0.20, 0.75])
HUMAN_GOAL = np.array([-0.10, 0.05, 0.75])
ROBOT_CUP = np.array([0.15, 0.0, 0.75])

SCENE = SceneSpec(
    BASE,
    YAW,
    objects=(ObjectSpec("cup_h", "cup", tuple(HUMAN_START)), ObjectSpec("cup_r", "cup", tuple(ROBOT_CUP))),
    human_seat=(0.0, 0.6, 0.75),
)


def cuppile_human() -> HumanReplay:
    """The human reaches its cup (0-1 s), carries it in an arc to the goal (1-3 s), withdraws (3-4 s)."""
    t = np.linspace(0.0, 4.0, 201)
    rest = np.array([-0.30, 0.40, 0.95])
    a, b = HUMAN_START + CUP_CENTRE, HUMAN_GOAL + CUP_CENTRE
    s = np.clip(t - 1.0, 0.0, 2.0) / 2.0
    carry = a + (b - a) * s[:, None] + np.outer(0.08 * np.sin(np.pi * s), [0.0, 0.0, 1.0])
    p = np.where((t < 1.0)[:, None], rest + (a - rest) * t[:, None], carry)
    p = np.where((t >= 3.0)[:, None], b + (rest - b) * (t - 3.0)[:, None], p)
    return HumanReplay(t, p, carries=(Carry("cup_h", 1.0, 3.0),))


def cuppile_plan() -> RobotPlan:
    """Pick the robot's cup, stack it on the human's cup (released touching its rim)."""
    start = S.home_pinch_position(SCENE) - [0.0, 0.0, 0.02]
    place = HUMAN_GOAL + [0.0, 0.0, 0.09 + 0.045]
    return pick_place_plan(start, ROBOT_CUP + CUP_CENTRE, place)


class _ControlLog:
    """Observer at the control rate: the inputs each control period ran with (for the bare replay)."""

    def __init__(self) -> None:
        self.ctrl: list[np.ndarray] = []
        self.mocap_pos: list[np.ndarray] = []
        self.mocap_quat: list[np.ndarray] = []
        self.eq_active: list[np.ndarray] = []
        self.model: mujoco.MjModel | None = None

    def __call__(self, ep: Episode) -> None:
        if self.model is None:  # the call at registration, before any step
            self.model = ep.model
            return
        d = ep.data
        self.ctrl.append(d.ctrl.copy())
        self.mocap_pos.append(d.mocap_pos.copy())
        self.mocap_quat.append(d.mocap_quat.copy())
        self.eq_active.append(d.eq_active.copy())


def _episode_vs_bare() -> tuple[float, float, float, int, bool]:
    """(episode wall [s], bare physics [s], build [s], physics steps, success) of one cup-pile episode."""
    log = _ControlLog()
    t0 = time.perf_counter()
    Episode(SCENE)  # build alone (a cached compile after the first run), to report its share
    build = time.perf_counter() - t0
    res = execute_plan(
        SCENE,
        cuppile_human(),
        cuppile_plan(),
        {"stacked": lambda e: P.resting_on(e, "cup_r", "cup_h")},
        observers=[(log, 100.0)],
    )
    wall = res.wall_time_s
    model = log.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    n_sub = res.physics_steps // len(log.ctrl)
    t0 = time.perf_counter()
    for k in range(len(log.ctrl)):
        data.ctrl[:] = log.ctrl[k]
        data.mocap_pos[:] = log.mocap_pos[k]
        data.mocap_quat[:] = log.mocap_quat[k]
        data.eq_active[:] = log.eq_active[k]
        mujoco.mj_step(model, data, nstep=n_sub)
    bare = time.perf_counter() - t0
    return wall, bare, build, res.physics_steps, res.success


def physics_step_us(repeats: int = 15, block: int = 200) -> float:
    """Median wall time of one ``mj_step`` on the cup-pile scene at home, in [us]."""
    model = S.build_scene(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=block)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=block)
        times.append((time.perf_counter() - t0) / block)
    return 1e6 * float(np.median(times))


def render_fps_640x480(n: int = 30) -> float:
    """Frames a second at 640x480 of the cup-pile scene (overview camera, fast preset)."""
    model = S.build_scene(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    from sim.render import render_fps  # imported here: the GL set-up only when this figure is measured

    return float(render_fps(model, data, 640, 480, n=n, preset="fast"))


def bench_sim(quick: bool = False) -> dict[str, float]:
    """``physics_step_us``, ``episode_wall_s``, ``episode_bare_physics_s``, ``episode_over_physics``,
    ``render_fps_640x480`` and extras: ``scene_compile_s`` (an uncached compile; episodes of one
    scene structure share it), the episode's build share, its ratio without the build, steps, success."""
    runs = [_episode_vs_bare() for _ in range(1 if quick else 3)]
    wall, bare, build, steps, ok = (np.median([r[i] for r in runs]) for i in range(5))
    # the ratios are taken within each run (both halves under the same machine load), then the median
    over = np.median([r[0] / r[1] for r in runs])
    steps_over = np.median([(r[0] - r[2]) / r[1] for r in runs])
    t0 = time.perf_counter()
    S.compile_scene(SCENE)
    compile_s = time.perf_counter() - t0
    out = {
        "physics_step_us": physics_step_us(5 if quick else 15),
        "scene_compile_s": compile_s,
        "episode_wall_s": float(wall),
        "episode_bare_physics_s": float(bare),
        "episode_over_physics": float(over),
        "episode_build_s": float(build),
        "episode_steps_over_physics": float(steps_over),
        "episode_physics_steps": float(steps),
        "episode_success": float(ok),
    }
    try:
        out["render_fps_640x480"] = render_fps_640x480(10 if quick else 30)
    except Exception as exc:  # no GL context on this machine: report, do not crash the bench
        print(f"bench_sim: rendering unavailable ({type(exc).__name__}: {exc})")
        out["render_fps_640x480"] = float("nan")
    return out


__all__ = ["bench_sim", "cuppile_human", "cuppile_plan", "physics_step_us", "render_fps_640x480"]


if __name__ == "__main__":
    for k, v in bench_sim(quick=False).items():
        print(f"{k:28s} {v:.4g}")
