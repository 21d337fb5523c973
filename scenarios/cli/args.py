"""The command line's argument types and the options several commands share.

Every bad value is an :class:`argparse.ArgumentTypeError` (argparse turns it
into one line and exit code 2) or a :class:`UsageError`.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import NoReturn

from scenarios.methods import RECOMMENDED, MethodSpecError, split_specs
from scenarios.sweep.isolation import DEFAULT_TIMEOUT_S
from scenarios.tasks import task_names
from tpinfer import TPInferError

PROG = "tpinfer-sim"


class UsageError(TPInferError, ValueError):
    """A command-line argument is invalid (a bad list, a missing display)."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message} (see {self.prog} --help)\n")


#: Most numbers a list argument (``--positions``, ``--demos``) may expand to.
MAX_LIST_ITEMS = 10_000


def int_list(text: str) -> list[int]:
    """``"1,3,5-7"`` -> [1, 3, 5, 6, 7]; a range is checked before it is expanded (:data:`MAX_LIST_ITEMS`)."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if part:
            out.extend(int_range(part, text))
        if len(out) > MAX_LIST_ITEMS:
            raise argparse.ArgumentTypeError(f"{text!r} has more than {MAX_LIST_ITEMS} numbers (the limit)")
    if not out:
        raise argparse.ArgumentTypeError(f"expected at least one number, got {text!r}")
    return out


RANGE = re.compile(r"^\s*([+-]?\d+)\s*(?:-\s*([+-]?\d+))?\s*$")


def int_range(part: str, text: str) -> range:
    """One item of :func:`int_list`: ``"5"`` or ``"5-7"`` (a range of at most :data:`MAX_LIST_ITEMS`)."""
    m = RANGE.match(part)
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


def vary_list(text: str) -> list[str]:
    """``"noise=0,0.002"`` -> ["noise=0.0", "noise=0.002"] (one variability, several values)."""
    name, sep, values = text.partition("=")
    try:
        nums = [float(v) for v in values.split(",") if v.strip()]
    except ValueError:
        nums = []
    if not sep or not name.strip() or not nums:
        raise argparse.ArgumentTypeError(f"expected NAME=V1,V2,.. (e.g. noise=0,0.002,0.005), got {text!r}")
    return [f"{name.strip()}={v!r}" for v in nums]


def spec_list(text: str) -> list[str]:
    """``"tp-auto(reg=1e-3, frame_fit='match'),promp"`` -> the method specs (commas inside parentheses kept)."""
    try:
        out = split_specs(text)
    except MethodSpecError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not out:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of methods, got {text!r}")
    if len(out) > MAX_LIST_ITEMS:
        raise argparse.ArgumentTypeError(f"{len(out)} methods; at most {MAX_LIST_ITEMS} are allowed")
    return out


def str_list(text: str) -> list[str]:
    """``"a, b,c"`` -> ["a", "b", "c"] (at most :data:`MAX_LIST_ITEMS` items)."""
    out = [p.strip() for p in text.split(",") if p.strip()]
    if not out:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, got {text!r}")
    if len(out) > MAX_LIST_ITEMS:
        raise argparse.ArgumentTypeError(f"{len(out)} items; at most {MAX_LIST_ITEMS} are allowed")
    return out


def timeout(text: str) -> float | None:
    """``--episode-timeout``: seconds > 0, or ``0`` / ``none`` for no limit (None)."""
    if text.strip().lower() in ("none", "off", "0", "0.0"):
        return None
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds (e.g. 600) or none, got {text!r}") from None
    if not (math.isfinite(val) and val > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds or none, got {text!r}")
    if val > MAX_TIMEOUT_S:
        raise argparse.ArgumentTypeError(f"{text!r} s is more than {MAX_TIMEOUT_S:g} s (7 days); give less, or none "
                                         "for no limit")
    return val


#: The longest ``--episode-timeout`` in [s] (7 days; the OS's waits take far less than its limits).
MAX_TIMEOUT_S = 7 * 24 * 3600.0


def timeout_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episode-timeout", type=timeout, default=DEFAULT_TIMEOUT_S, metavar="SECONDS",
                   help=f"wall-clock limit of one episode, in s (default {DEFAULT_TIMEOUT_S:g}; 0 or none: "
                        "no limit); an episode past it is killed and recorded as 'timeout after N s'")


def check_video(path: str | None) -> str | None:
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in (".mp4", ".gif", ".webm", ".mkv", ".avi"):
        raise UsageError(f"--video {path!r}: give a video file name ending in .mp4")
    if not p.parent.exists():
        raise UsageError(f"--video {path!r}: folder {str(p.parent)!r} does not exist")
    if p.is_dir():
        raise UsageError(f"--video {path!r} is a folder; give a file name ending in .mp4")
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as exc:
        raise UsageError(f"--video {path!r}: cannot write it ({exc.strerror or exc}); choose a writable "
                         "folder") from None
    if not existed:
        p.unlink(missing_ok=True)
    return str(p)


def out_npz(path: str) -> Path:
    """An ``--out`` data file: a name ending in .npz in a folder that exists."""
    out = Path(path)
    if out.suffix != ".npz":
        raise UsageError(f"--out {path!r}: give a file name ending in .npz")
    if not out.parent.exists():
        raise UsageError(f"--out {path!r}: folder {str(out.parent)!r} does not exist")
    return out


def tasks_help() -> str:
    """The registered task names, from the task registry."""
    return ", ".join(task_names())


def methods_help() -> str:
    """How to name a method (``tpinfer-sim methods`` lists the presets)."""
    return (f"a method spec NAME or NAME(key=value, ...): a built-in preset (tpinfer-sim methods lists them; "
            f"recommended: {RECOMMENDED}) or your own module:Class / path/file.py:Class")


def episode_args(p: argparse.ArgumentParser, *, method: bool = True) -> None:
    p.add_argument("task", help=f"task name: {tasks_help()}")
    p.add_argument("--position", type=int, default=1, help="setup number, from 1 (default 1)")
    p.add_argument("--demo", type=int, default=1, help="test demonstration number, from 1 (default 1)")
    if method:
        p.add_argument("--method", default=RECOMMENDED, help=f"{methods_help()} (default {RECOMMENDED})")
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


def observe_options(p: argparse.ArgumentParser, *, sweep: bool = False) -> None:
    """``--observe`` (``run``: one fraction; ``eval``: a list, a sweep dimension) and ``--replan-hz R``
    (online interaction, scenarios.online)."""
    p.add_argument("--observe", type=float_list if sweep else float, default=None,
                   metavar="F1,F2,.." if sweep else "F",
                   help="the method sees the human movement up to this fraction of its duration, predicts, and "
                        "the robot starts while the human finishes (0 < F <= 1; 1 or absent: the whole movement, "
                        "then the robot)" + ("; a list is a sweep dimension, e.g. 0.5,0.7,1.0" if sweep else ""))
    p.add_argument("--replan-hz", type=float, default=None, metavar="R",
                   help="with --observe < 1: predict again R times a second while the human moves, each new plan "
                        "blended in over 0.5 s")


def float_list(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated numbers, e.g. 0.5,0.7,1.0") from None



__all__ = ["MAX_LIST_ITEMS", "PROG", "Parser", "UsageError", "check_video", "episode_args", "float_list", "int_list",
           "methods_help", "observe_options", "out_npz", "spec_list", "str_list", "tasks_help", "timeout",
           "timeout_option", "vary_list"]
