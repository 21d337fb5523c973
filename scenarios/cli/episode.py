"""``run`` (one episode), ``execute`` (a given trajectory in a demonstration's scene), ``view`` (the viewer)."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import episode, sweep
from scenarios.cli.args import UsageError, check_video, episode_args, observe_options, timeout_option
from scenarios.cli.output import print_episode
from scenarios.data.npz import read_npz
from scenarios.episode import EpisodeRecord
from scenarios.methods import check_method
from tpinfer import DataFileError


def cmd_run(args: argparse.Namespace) -> int:
    """``tpinfer-sim run TASK ...``: one episode in a supervised child process, its record printed."""
    task = episode.resolve_task(args.task, args.setups)
    episode.check_episode(task, args.position, args.demo, args.protocol, args.data)
    spec = episode.EpisodeSpec(task.name, args.position, args.demo, args.protocol, check_method(args.method),
                               args.seed, data=args.data, setups=args.setups,
                               observe=episode.check_observe(args.observe, args.replan_hz), replan_hz=args.replan_hz)
    if args.setups is not None and args.data is None:
        needed = range(1, task.n_positions + 1) if args.protocol == "test3" else [args.position]
        episode.check_layouts(task, needed, args.seed)
    out = sweep.run_isolated_episode(spec, video=check_video(args.video), timeout=args.episode_timeout)
    print_episode(EpisodeRecord.from_json(out), args.json)
    return 0


def load_trajectory(path: str) -> tuple[np.ndarray, np.ndarray]:
    """``robot`` (T, 3) and ``gripper`` (T,) from an npz file, or :class:`tpinfer.DataFileError`."""
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"--trajectory {path!r}: no such file; give an .npz with robot (T, 3) and gripper (T,)")
    data = read_npz(p, f"--trajectory {path!r}", hint="write robot (T, 3) and gripper (T,) with numpy.savez")
    missing = {"robot", "gripper"} - set(data)
    if missing:
        raise DataFileError(f"--trajectory {path!r}: missing array(s) {', '.join(sorted(missing))}; "
                            "the npz needs robot (T, 3) and gripper (T,)")
    try:
        robot = np.asarray(data["robot"], dtype=np.float64)
        gripper = np.asarray(data["gripper"], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise DataFileError(f"--trajectory {path!r}: robot and gripper must be numeric arrays ({exc})") from None
    if robot.ndim != 2 or robot.shape[1] != 3 or robot.shape[0] < 2:
        raise DataFileError(f"--trajectory {path!r}: robot must be (T, 3) with T >= 2, got {robot.shape}")
    if gripper.shape != (robot.shape[0],):
        raise DataFileError(f"--trajectory {path!r}: gripper must be ({robot.shape[0]},), got {gripper.shape}")
    if not (np.isfinite(robot).all() and np.isfinite(gripper).all()):
        raise DataFileError(f"--trajectory {path!r}: robot and gripper must be finite (no NaN/inf)")
    return robot, gripper


def cmd_execute(args: argparse.Namespace) -> int:
    """``tpinfer-sim execute TASK --trajectory FILE.npz``: a given robot movement in a demonstration's scene."""
    task = episode.resolve_task(args.task)
    episode.check_episode(task, args.position, args.demo, "test1")
    robot, gripper = load_trajectory(args.trajectory)
    res = episode.execute_episode(task, args.position, args.demo, robot, gripper, args.seed,
                                  trajectory=args.trajectory, video=check_video(args.video))
    print_episode(res, args.json)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """``tpinfer-sim view TASK ...``: one episode in the interactive MuJoCo viewer."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("view needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                         "on a headless machine use `tpinfer-sim run TASK --video FILE.mp4` instead")
    task = episode.resolve_task(args.task)
    episode.check_episode(task, args.position, args.demo, args.protocol)
    method = check_method(args.method)
    res = view_episode(task.name, args.position, args.demo, method, args.protocol, args.seed, speed=args.speed)
    print_episode(res, False)
    return 0


def view_episode(task: str, position: int, demo: int, method: str, protocol_name: str, seed: int, *,
                 speed: float = 1.0) -> EpisodeRecord:
    """Run one episode (:func:`scenarios.episode.run_episode`) in :func:`mujoco.viewer.launch_passive`,
    paced at ``speed`` x real time.

    The window stays open after the episode until the user closes it.
    Returns the episode's record (as ``run`` prints it).
    """
    import mujoco.viewer  # the interactive viewer: only with a display

    if not speed > 0:
        raise UsageError(f"--speed must be positive, got {speed}")
    state: dict[str, Any] = {}

    def show(ep: Any) -> None:
        viewer = state.get("viewer")
        if viewer is None:
            viewer = state["viewer"] = mujoco.viewer.launch_passive(ep.model, ep.data)
            state["t0"], state["sim0"] = time.perf_counter(), ep.time
        if not viewer.is_running():
            return
        viewer.sync()
        lag = (ep.time - state["sim0"]) / speed - (time.perf_counter() - state["t0"])
        if lag > 0:
            time.sleep(lag)

    res = episode.run_episode(task, position, demo, method, protocol_name, seed, observers=((show, 60.0),))
    viewer = state.get("viewer")
    while viewer is not None and viewer.is_running():
        time.sleep(0.05)
    return res


def register(sub: Any) -> None:
    """Add ``run``, ``execute`` and ``view`` to the subcommands."""
    p = sub.add_parser("run", help="one episode: fit, predict, execute, score")
    episode_args(p)
    p.add_argument("--video", metavar="FILE.mp4", help="render the episode into this MP4")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    observe_options(p)
    timeout_option(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("execute", help="execute a given robot trajectory in a demonstration's scene")
    episode_args(p, method=False)
    p.add_argument("--trajectory", required=True, metavar="FILE.npz", help="npz with robot (T, 3), gripper (T,)")
    p.add_argument("--video", metavar="FILE.mp4", help="render the episode into this MP4")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_execute)

    p = sub.add_parser("view", help="watch an episode in the interactive MuJoCo viewer (needs a display)")
    episode_args(p)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, x real time (default 1)")
    p.set_defaults(func=cmd_view)


__all__ = ["cmd_execute", "cmd_run", "cmd_view", "load_trajectory", "register", "view_episode"]
