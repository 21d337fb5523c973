"""The ``tpinfer-sim`` command line (DESIGN.md "Command line").

Subcommands: ``run`` (one episode), ``execute`` (a given trajectory in a
demonstration's scene), ``demos`` (export a task's demonstrations), ``eval``
(a sweep with its report), ``bench`` (speed figures), ``view`` (the
interactive viewer). Every user error prints one line
``tpinfer-sim: error: ...`` on stderr and exits with code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

from scenarios.sweep.isolation import DEFAULT_TIMEOUT_S, Interrupted, describe_base_exception, signals_interrupt
from tpinfer import TPInferError, __version__

PROG = "tpinfer-sim"


class UsageError(TPInferError, ValueError):
    """A command-line argument is invalid (a bad list, a missing display)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message} (see {self.prog} --help)\n")


#: Most numbers a list argument (``--positions``, ``--demos``) may expand to.
MAX_LIST_ITEMS = 10_000


def _int_list(text: str) -> list[int]:
    """``"1,3,5-7"`` -> [1, 3, 5, 6, 7]; a range is checked before it is expanded (:data:`MAX_LIST_ITEMS`)."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if part:
            out.extend(_int_range(part, text))
        if len(out) > MAX_LIST_ITEMS:
            raise argparse.ArgumentTypeError(f"{text!r} has more than {MAX_LIST_ITEMS} numbers (the limit)")
    if not out:
        raise argparse.ArgumentTypeError(f"expected at least one number, got {text!r}")
    return out


_RANGE = re.compile(r"^\s*([+-]?\d+)\s*(?:-\s*([+-]?\d+))?\s*$")


def _int_range(part: str, text: str) -> range:
    """One item of :func:`_int_list`: ``"5"`` or ``"5-7"`` (a range of at most :data:`MAX_LIST_ITEMS`)."""
    m = _RANGE.match(part)
    if m is None:
        raise argparse.ArgumentTypeError(f"expected numbers like 1,2,5-7, got {text!r}")
    a = int(m.group(1))
    b = a if m.group(2) is None else int(m.group(2))
    if b < a:
        raise argparse.ArgumentTypeError(f"range {part!r} ends before it starts; write it as {b}-{a}")
    if b - a + 1 > MAX_LIST_ITEMS:
        raise argparse.ArgumentTypeError(
            f"range {part!r} has {b - a + 1} numbers; at most {MAX_LIST_ITEMS} are allowed")
    return range(a, b + 1)


def _vary_list(text: str) -> list[str]:
    """``"noise=0,0.002"`` -> ["noise=0.0", "noise=0.002"] (one variability, several values)."""
    name, sep, values = text.partition("=")
    try:
        nums = [float(v) for v in values.split(",") if v.strip()]
    except ValueError:
        nums = []
    if not sep or not name.strip() or not nums:
        raise argparse.ArgumentTypeError(f"expected NAME=V1,V2,.. (e.g. noise=0,0.002,0.005), got {text!r}")
    return [f"{name.strip()}={v!r}" for v in nums]


def _recommended() -> str:
    from scenarios.methods import RECOMMENDED

    return RECOMMENDED


def _spec_list(text: str) -> list[str]:
    """``"tp-auto(reg=1e-3, frame_fit='match'),promp"`` -> the method specs (commas inside parentheses kept)."""
    from scenarios.methods import MethodSpecError, split_specs

    try:
        out = split_specs(text)
    except MethodSpecError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not out:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of methods, got {text!r}")
    if len(out) > MAX_LIST_ITEMS:
        raise argparse.ArgumentTypeError(f"{len(out)} methods; at most {MAX_LIST_ITEMS} are allowed")
    return out


def _str_list(text: str) -> list[str]:
    """``"a, b,c"`` -> ["a", "b", "c"] (at most :data:`MAX_LIST_ITEMS` items)."""
    out = [p.strip() for p in text.split(",") if p.strip()]
    if not out:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, got {text!r}")
    if len(out) > MAX_LIST_ITEMS:
        raise argparse.ArgumentTypeError(f"{len(out)} items; at most {MAX_LIST_ITEMS} are allowed")
    return out


def _timeout(text: str) -> float | None:
    """``--episode-timeout``: seconds > 0, or ``0`` / ``none`` for no limit (None)."""
    if text.strip().lower() in ("none", "off", "0", "0.0"):
        return None
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds (e.g. 600) or none, got {text!r}") from None
    if not (math.isfinite(val) and val > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds or none, got {text!r}")
    return val


def _timeout_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episode-timeout", type=_timeout, default=DEFAULT_TIMEOUT_S, metavar="SECONDS",
                   help=f"wall-clock limit of one episode, in s (default {DEFAULT_TIMEOUT_S:g}; 0 or none: "
                        "no limit); an episode past it is killed and recorded as 'timeout after N s'")


# ---------------------------------------------------------------- output
def _yes(b: Any) -> str:
    return "yes" if b else "no"


def _num(x: Any, unit: str, nd: int = 4) -> str:
    return "n/a" if x is None else f"{x:.{nd}g} {unit}".rstrip()


def _print_episode(res: Any, as_json: bool) -> None:
    """Print an :class:`~scenarios.record.EpisodeRecord`: one JSON object, or a few readable lines."""
    if as_json:
        print(json.dumps(res.to_json(), sort_keys=True, allow_nan=False))
        return
    protocol = res.get("protocol")
    proto = f"Test {protocol[-1]}" if protocol in ("test1", "test2", "test3") else (protocol or "-")
    print(f"{res['task']} position {res['position']} demo {res['demo']}, method {res['method']}, "
          f"{proto}, seed {res['seed']}")
    preds = ", ".join(f"{k} {_yes(v)}" for k, v in res.get("predicates", {}).items()) or "none evaluated"
    print(f"success: {_yes(res['success'])}  (predicates: {preds})")
    if res.get("failure"):
        print(f"failure: {res['failure']}")
    print(f"task-point error {_num(res.get('task_error_m'), 'm')}, RMSE {_num(res.get('rmse_m'), 'm')}, "
          f"jerk {_num(res.get('jerk'), 'm/s^3')}")
    unseen = res.get("unseen_frame_relations")
    if unseen:
        pairs = ", ".join("/".join(p) for p in unseen)
        print(f"extrapolation: the robot model's frames {pairs} sit relative to each other as no training "
              "demonstration showed")
    fit, pr = res.get("method_fit_s"), res.get("method_predict_s")
    extra = "" if fit is None else f" (fit {fit:.3g} s, predict {pr:.3g} s)" if pr is not None else \
        f" (fit {fit:.3g} s)"
    print(f"simulated {res.get('sim_time_s', 0.0):.2f} s in {res.get('wall_time_s', 0.0):.2f} s wall{extra}")
    if res.get("video"):
        print(f"video: {res['video']}")


def _check_video(path: str | None) -> str | None:
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in (".mp4", ".gif", ".webm", ".mkv", ".avi"):
        raise UsageError(f"--video {path!r}: give a video file name ending in .mp4")
    if not p.parent.exists():
        raise UsageError(f"--video {path!r}: folder {str(p.parent)!r} does not exist")
    return str(p)


# ---------------------------------------------------------------- commands
def _cmd_run(args: argparse.Namespace) -> int:
    from scenarios import episode as protocol
    from scenarios.methods import check_method

    task = protocol.resolve_task(args.task, args.setups)
    protocol.check_episode(task, args.position, args.demo, args.protocol, args.data)
    method = check_method(args.method)
    from scenarios import sweep
    from scenarios.episode.record import EpisodeRecord

    observe = protocol.check_observe(args.observe, args.replan_hz)
    spec = protocol.EpisodeSpec(task.name, args.position, args.demo, args.protocol, method, args.seed,
                                data=args.data, setups=args.setups, observe=observe, replan_hz=args.replan_hz)
    if args.setups is not None and args.data is None:
        needed = range(1, task.n_positions + 1) if args.protocol == "test3" else [args.position]
        protocol.check_layouts(task, needed, args.seed)
    out = sweep.run_isolated_episode(spec, video=_check_video(args.video), timeout=args.episode_timeout)
    res = EpisodeRecord.from_json(out)
    _print_episode(res, args.json)
    return 0


def load_trajectory(path: str) -> tuple[Any, Any]:
    """``robot`` (T, 3) and ``gripper`` (T,) from an npz file, or :class:`tpinfer.DataFileError`."""
    import numpy as np

    from tpinfer import DataFileError

    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"--trajectory {path!r}: no such file; give an .npz with robot (T, 3) and gripper (T,)")
    from scenarios.data.npz import read_npz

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


def _cmd_execute(args: argparse.Namespace) -> int:
    from scenarios import episode as protocol

    task = protocol.resolve_task(args.task)
    protocol.check_episode(task, args.position, args.demo, "test1")
    robot, gripper = load_trajectory(args.trajectory)
    res = protocol.execute_episode(task, args.position, args.demo, robot, gripper, args.seed,
                                   trajectory=args.trajectory, video=_check_video(args.video))
    _print_episode(res, args.json)
    return 0


def _out_npz(path: str) -> Path:
    """An ``--out`` data file: a name ending in .npz in a folder that exists."""
    out = Path(path)
    if out.suffix != ".npz":
        raise UsageError(f"--out {path!r}: give a file name ending in .npz")
    if not out.parent.exists():
        raise UsageError(f"--out {path!r}: folder {str(out.parent)!r} does not exist")
    return out


def _cmd_demos(args: argparse.Namespace) -> int:
    from scenarios import episode as protocol
    from scenarios.data import npz as dataset

    task = protocol.resolve_task(args.task)
    out = _out_npz(args.out)
    if args.positions:
        for p in args.positions:
            protocol.check_episode(task, p, 1, "test1")
    demos = protocol.generate_task_demos(task, args.positions, seed=args.seed)
    dataset.save_demos(out, demos)
    n_pos = len(args.positions) if args.positions else task.n_positions
    print(f"wrote {len(demos)} demonstrations of {task.name} ({n_pos} positions, seed {args.seed}) to {out}")
    return 0


def _cmd_import(args: argparse.Namespace) -> int:
    """``tpinfer-sim import TASK FILE... --mapping MAP --out DATA.npz`` (docs/recordings.md)."""
    from scenarios import episode as protocol
    from scenarios.data import npz as dataset
    from scenarios.data.importer import import_recordings, load_mapping

    task = protocol.resolve_task(args.task)
    out = _out_npz(args.out)
    demos = import_recordings(task, args.files, load_mapping(args.mapping))
    dataset.save_demos(out, demos)
    positions = sorted({d.meta["position"] for d in demos})
    print(f"wrote {len(demos)} recorded demonstrations of {task.name} (positions "
          f"{', '.join(map(str, positions))}) from {len(args.files)} file(s) to {out}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from scenarios import report, sweep
    from scenarios.tasks.base import task_names

    if args.data is not None:
        from scenarios.data.source import tasks_in

        tasks = args.tasks or tasks_in(args.data)
    else:
        tasks = args.tasks or task_names()
    seeds = args.seeds if args.seeds is not None else [args.seed]
    specs = sweep.plan_sweep(tasks, args.methods, args.protocols, args.positions, args.demos, seeds,
                             data=args.data, setups=args.setups, vary=args.vary, observe=args.observe,
                             replan_hz=args.replan_hz)
    out = Path(args.out)
    with sweep.FolderLock(out) as lock:  # held for the whole sweep, --fresh and the report included
        if args.fresh:
            sweep.discard_results(lock)
        _say_resuming(specs, out)
        t0 = time.perf_counter()
        try:
            results = sweep.run_sweep(specs, out, workers=args.workers, executor=args.executor,
                                      progress=not args.quiet, episode_timeout=args.episode_timeout, lock=lock)
        except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM as Interrupted: the workers are stopped
            return _say_interrupted(exc, out)
        wall = time.perf_counter() - t0
        command = " ".join([PROG, *map(shlex.quote, args.argv)])
        paths = report.write_report(results, out, seed=seeds[0], plots=not args.no_plots, command=command,
                                    wall_time_s=wall)
    _print_summary(json.loads(paths["summary"].read_text()), len(results), wall, out, paths, args.json)
    return 0


def _say_resuming(specs: list[Any], out: Path) -> None:
    """One line on stderr when some of ``specs`` are already in ``out``'s results."""
    from scenarios import sweep

    path = out / sweep.RESULTS_FILE
    wanted = {s.key for s in specs}
    done = sum(sweep.result_key(r) in wanted for r in sweep.load_results(path))
    if done:
        print(f"{PROG}: resuming: {done} of {len(specs)} episodes already in {path} "
              "(use --fresh to recompute them, e.g. after changing the code)", file=sys.stderr)


def _say_interrupted(exc: BaseException, out: Path) -> int:
    """One line on how to resume a stopped sweep; the exit status 128 + signal (130 SIGINT, 143 SIGTERM)."""
    from scenarios import sweep

    signum = getattr(exc, "signum", int(signal.SIGINT))
    path = out / sweep.RESULTS_FILE
    done = len(sweep.load_results(path))
    print(f"{PROG}: stopped by {signal.Signals(signum).name}; {done} episode(s) saved in {path}: "
          "run the same command again to resume", file=sys.stderr)
    return 128 + signum


def _print_summary(summary: dict[str, Any], n: int, wall: float, out: Path, paths: dict[str, Any],
                   as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, sort_keys=True))
        return
    print(f"{n} episodes in {wall:.1f} s -> {out}")
    for task, methods in summary["tasks"].items():
        for m, protos in methods.items():
            cells = ", ".join(f"{p} {st['success_rate']:.2f} [{st['success_ci95'][0]:.2f}, "
                              f"{st['success_ci95'][1]:.2f}] ({st['n_success']}/{st['n']})"
                              if st.get("success_ci95") else f"{p} n/a (0/0)" for p, st in protos.items())
            print(f"  {task:<10} {m:<8} success {cells}")
    print(f"report: {paths['report']}")


def _cmd_validate(args: argparse.Namespace) -> int:
    from scenarios.data import source as datasource
    from scenarios.sweep import validate as validate

    tasks = datasource.tasks_in(args.data)
    jobs = validate.jobs_for(tasks, data=args.data, shift_radii=args.shift_radii)
    t0 = time.perf_counter()
    outcomes = list(validate.run_checks(jobs, workers=max(1, min(args.workers, os.cpu_count() or 1))))
    if args.json:
        print(json.dumps({"data": args.data, "outcomes": outcomes, "wall_time_s": time.perf_counter() - t0},
                         sort_keys=True))
        return 0
    print("\n".join(validate.summary_lines(outcomes)))
    print(f"{2 * len(jobs)} episodes in {time.perf_counter() - t0:.1f} s")
    return 0


def _cmd_methods(args: argparse.Namespace) -> int:
    """``tpinfer-sim methods [--json]``: the built-in presets by group, one line each."""
    from scenarios.methods import GROUPS, REGISTRY, describe

    if args.json:
        print(json.dumps([describe(name) for name in REGISTRY], sort_keys=True))
        return 0
    titles = {"method": "methods", "baseline": "baselines", "ceiling": "ceilings (upper bounds, not methods)"}
    width = max(len(n) for n in REGISTRY) + len(" (recommended)")
    for group in GROUPS:
        print(f"{titles[group]}:")
        for p in (p for p in REGISTRY.values() if p.group == group):
            name = p.name + (" (recommended)" if p.recommended else "")
            print(f"  {name:<{width}}  {p.help}")
    print("\nGive options as NAME(key=value, ...), e.g. tp-auto(frame_fit='match'); your own method as "
          "module:Class or path/file.py:Class (examples/my_method.py). --json lists every parameter.")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from scenarios.bench import run_bench

    figures = run_bench(quick=args.quick)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        width = max((len(k) for k in figures), default=0)
        for key, val in figures.items():
            print(f"{key:<{width}}  {val:.4g}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("view needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                         "on a headless machine use `tpinfer-sim run TASK --video FILE.mp4` instead")
    from scenarios import episode as protocol
    from scenarios.methods import check_method

    task = protocol.resolve_task(args.task)
    protocol.check_episode(task, args.position, args.demo, args.protocol)
    check_method(args.method)
    res = view_episode(task, args.position, args.demo, args.method, args.protocol, args.seed, speed=args.speed)
    _print_episode(res, False)
    return 0


def view_episode(task: Any, position: int, demo: int, method: str, protocol_name: str, seed: int, *,
                 speed: float = 1.0) -> Any:
    """Run one episode (:func:`scenarios.protocol.run_episode`) in :func:`mujoco.viewer.launch_passive`,
    paced at ``speed`` x real time.

    The window stays open after the episode until the user closes it.
    Returns the episode's :class:`~scenarios.record.EpisodeRecord` (as ``run`` prints it).
    """
    import mujoco.viewer

    from scenarios import episode as protocol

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

    res = protocol.run_episode(task, position, demo, method, protocol_name, seed, observers=((show, 60.0),))
    viewer = state.get("viewer")
    while viewer is not None and viewer.is_running():
        time.sleep(0.05)
    return res


# ---------------------------------------------------------------- parser
def _tasks_help() -> str:
    """The registered task names, from the task registry."""
    from scenarios.tasks import task_names

    return ", ".join(task_names())


def _methods_help() -> str:
    """How to name a method (``tpinfer-sim methods`` lists the presets)."""
    from scenarios.methods import RECOMMENDED

    return (f"a method spec NAME or NAME(key=value, ...): a built-in preset (tpinfer-sim methods lists them; "
            f"recommended: {RECOMMENDED}) or your own module:Class / path/file.py:Class")


def _episode_args(p: argparse.ArgumentParser, *, method: bool = True) -> None:
    p.add_argument("task", help=f"task name: {_tasks_help()}")
    p.add_argument("--position", type=int, default=1, help="setup number, from 1 (default 1)")
    p.add_argument("--demo", type=int, default=1, help="test demonstration number, from 1 (default 1)")
    if method:
        p.add_argument("--method", default=_recommended(), help=f"{_methods_help()} (default {_recommended()})")
        p.add_argument("--protocol", choices=("test1", "test2", "test3"), default="test2",
                       help="test1: fit on all nine; test2: leave the test demonstration out (default); "
                            "test3: leave its position out (fit on every other position)")
        p.add_argument("--data", metavar="DATA.npz", default=None,
                       help="take the demonstrations from this npz data file (or folder of them) instead of "
                            "the generator (tpinfer-sim demos / import write them)")
        p.add_argument("--setups", metavar="FILE.json", default=None,
                       help="demonstrate the task on your own table layouts (a JSON list of setups: name, "
                            "human_xy, human_yaw, robot_xy, robot_yaw, ...); positions 1..n of the file")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default 0)")


def _observe_options(p: argparse.ArgumentParser, *, sweep: bool = False) -> None:
    """``--observe`` (``run``: one fraction; ``eval``: a list, a sweep dimension) and ``--replan-hz R``
    (online interaction, scenarios.online)."""
    p.add_argument("--observe", type=_float_list if sweep else float, default=None,
                   metavar="F1,F2,.." if sweep else "F",
                   help="the method sees the human movement up to this fraction of its duration, predicts, and "
                        "the robot starts while the human finishes (0 < F <= 1; 1 or absent: the whole movement, "
                        "then the robot)" + ("; a list is a sweep dimension, e.g. 0.5,0.7,1.0" if sweep else ""))
    p.add_argument("--replan-hz", type=float, default=None, metavar="R",
                   help="with --observe < 1: predict again R times a second while the human moves, each new plan "
                        "blended in over 0.5 s")


def _float_list(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated numbers, e.g. 0.5,0.7,1.0") from None


def _eval_parser(sub: Any) -> None:
    """The ``eval`` subcommand's arguments."""
    p = sub.add_parser("eval", help="a sweep over tasks, positions, demos, protocols and methods, with a report")
    p.add_argument("--tasks", type=_str_list, default=None, help="comma-separated tasks (default all)")
    p.add_argument("--methods", type=_spec_list, default=[_recommended()],
                   help=f"comma-separated method specs: {_methods_help()} (default {_recommended()})")
    p.add_argument("--protocols", type=_str_list, default=["test1", "test2"],
                   help="test1, test2 (the thesis' tests, the default) and test3 (leave one position out)")
    p.add_argument("--positions", type=_int_list, default=None, help="e.g. 1,2 or 1-3 (default all)")
    p.add_argument("--demos", type=_int_list, default=None, help="e.g. 1-9 (default all)")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default 0)")
    p.add_argument("--seeds", type=_int_list, default=None,
                   help="several demonstration seeds in one sweep, e.g. 0,1,2 (overrides --seed)")
    p.add_argument("--data", metavar="DATA.npz", default=None,
                   help="take the demonstrations from this npz data file (or folder of them); tasks, positions "
                        "and demos default to those in the data")
    p.add_argument("--setups", metavar="FILE.json", default=None,
                   help="demonstrate the tasks on your own table layouts (JSON list of setups)")
    p.add_argument("--vary", type=_vary_list, default=None, metavar="NAME=V1,V2,..",
                   help="sweep one variability of the generated demonstrations (SI units), e.g. noise=0,0.002,0.005 "
                        "(marker noise [m]), dropout=0,0.1,0.2 (occluded fraction), big_move_prob=0,0.15,0.3 "
                        "(outlier movements), timing=0,0.3,0.6 (rhythm spread)")
    _observe_options(p, sweep=True)
    p.add_argument("--workers", type=int, default=None,
                   help="parallel worker processes (default and at most: the cores available)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local process pool or Ray (RAY_ADDRESS for a cluster)")
    p.add_argument("--out", default="eval_results", metavar="DIR", help="output folder (default eval_results)")
    p.add_argument("--fresh", action="store_true", help="discard the results already in --out and recompute")
    _timeout_option(p)
    p.add_argument("--no-plots", action="store_true", help="skip the plots (summary.json and report.md only)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout")
    p.set_defaults(func=_cmd_eval)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG,
                     description="Task-parameter inference in human-robot interaction, judged by physics.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="one episode: fit, predict, execute, score")
    _episode_args(p)
    p.add_argument("--video", metavar="FILE.mp4", help="render the episode into this MP4")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _observe_options(p)
    _timeout_option(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("execute", help="execute a given robot trajectory in a demonstration's scene")
    _episode_args(p, method=False)
    p.add_argument("--trajectory", required=True, metavar="FILE.npz", help="npz with robot (T, 3), gripper (T,)")
    p.add_argument("--video", metavar="FILE.mp4", help="render the episode into this MP4")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_execute)

    p = sub.add_parser("demos", help="write a task's demonstrations (all positions) to an npz")
    p.add_argument("task", help="task name")
    p.add_argument("--positions", type=_int_list, default=None, help="e.g. 1,2 or 1-3 (default all)")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default 0)")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="output file")
    p.set_defaults(func=_cmd_demos)

    p = sub.add_parser("import", help="import Motive CSV / C3D recordings as an npz data file (docs/recordings.md)")
    p.add_argument("task", help="task name")
    p.add_argument("files", nargs="+", metavar="FILE", help="Motive CSV (.csv) or C3D (.c3d) recordings")
    p.add_argument("--mapping", required=True, metavar="MAP", help="mapping file (.toml or .json)")
    p.add_argument("--out", required=True, metavar="DATA.npz", help="output file")
    p.set_defaults(func=_cmd_import)

    _eval_parser(sub)

    p = sub.add_parser("validate", help="run each demonstration's own robot movement (the oracle) and the "
                                        "oracle shifted 1.5 cup radii in its scene; list those that cannot judge")
    p.add_argument("data", metavar="DATA.npz", help="npz data file (or folder of them)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--shift-radii", type=float, default=1.5, help="shift of the shifted oracle in cup radii")
    p.add_argument("--json", action="store_true", help="print every outcome as one JSON object")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("methods", help="the built-in methods, baselines and ceilings, a line each")
    p.add_argument("--json", action="store_true", help="one JSON list: name, group, recommended, help, params")
    p.set_defaults(func=_cmd_methods)

    p = sub.add_parser("bench", help="speed figures of the methods and the simulator")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("view", help="watch an episode in the interactive MuJoCo viewer (needs a display)")
    _episode_args(p)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, x real time (default 1)")
    p.set_defaults(func=_cmd_view)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit status (2 for a user error, 128 + signal when stopped)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    with signals_interrupt():  # SIGTERM as SIGINT: the sweep stops its workers, then says how to resume
        try:
            return int(args.func(args) or 0)
        except KeyboardInterrupt as exc:
            name = exc.name if isinstance(exc, Interrupted) else "SIGINT"
            print(f"{PROG}: interrupted ({name})", file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 130
        except SystemExit as exc:  # argparse exits above; here only user code (a method module) exits
            return _fail(UsageError(f"user code called sys.exit ({describe_base_exception(exc)}) while "
                                    f"{args.command} was loading it; a method must not exit"))
        except (TPInferError, OSError) as exc:
            return _fail(exc)
        except Exception as exc:
            from sim.errors import SimError

            if isinstance(exc, SimError):
                return _fail(exc)
            raise


def _fail(exc: BaseException) -> int:
    msg = " ".join(str(exc).split()) or type(exc).__name__
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
