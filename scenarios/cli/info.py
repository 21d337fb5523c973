"""``methods`` (the built-in presets by group) and ``bench`` (speed figures)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from scenarios import bench
from scenarios.methods import GROUPS, REGISTRY, describe

#: How ``methods`` titles each group.
GROUP_TITLES = {"method": "methods", "baseline": "baselines", "ceiling": "ceilings (upper bounds, not methods)"}


def cmd_methods(args: argparse.Namespace) -> int:
    """``tpinfer-sim methods [--json]``: the built-in presets by group, one line each."""
    if args.json:
        print(json.dumps([describe(name) for name in REGISTRY], sort_keys=True))
        return 0
    width = max(len(n) for n in REGISTRY) + len(" (recommended)")
    for group in GROUPS:
        print(f"{GROUP_TITLES[group]}:")
        for p in (p for p in REGISTRY.values() if p.group == group):
            name = p.name + (" (recommended)" if p.recommended else "")
            print(f"  {name:<{width}}  {p.help}")
    print("\nGive options as NAME(key=value, ...), e.g. tp-auto(frame_fit='match'); your own method as "
          "module:Class or path/file.py:Class (examples/my_method.py). --json lists every parameter.")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """``tpinfer-sim bench [--json] [--quick]``: speed figures (medians; ratios against a baseline in one run)."""
    figures = bench.run_bench(quick=args.quick)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        width = max((len(k) for k in figures), default=0)
        for key, val in figures.items():
            print(f"{key:<{width}}  {val:.4g}")
    return 0


def register(sub: Any) -> None:
    """Add ``methods`` and ``bench`` to the subcommands."""
    p = sub.add_parser("methods", help="the built-in methods, baselines and ceilings, a line each")
    p.add_argument("--json", action="store_true", help="one JSON list: name, group, recommended, help, params")
    p.set_defaults(func=cmd_methods)

    p = sub.add_parser("bench", help="speed figures of the methods and the simulator")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=cmd_bench)


__all__ = ["cmd_bench", "cmd_methods", "register"]
