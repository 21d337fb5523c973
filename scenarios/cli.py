"""The ``tpinfer-sim`` command line."""

from __future__ import annotations

import argparse
import json
import sys

from tpinfer import TPInferError, __version__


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tpinfer-sim",
        description="Task-parameter inference in human-robot interaction, judged by physics.",
    )
    parser.add_argument("--version", action="version", version=f"tpinfer-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("bench", help="speed figures of the methods and the simulator")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=_cmd_bench)
    return parser


class _Parser(argparse.ArgumentParser):
    pass


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TPInferError as exc:
        print(f"tpinfer-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
