"""The ``tpinfer-sim`` command line (DESIGN.md "Command line").

One module a family of subcommands, each with a ``register(sub)``:
:mod:`~scenarios.cli.episode` (``run``, ``execute``, ``view``),
:mod:`~scenarios.cli.data` (``demos``, ``import``, ``validate``),
:mod:`~scenarios.cli.sweep` (``eval``), :mod:`~scenarios.cli.info`
(``methods``, ``bench``), :mod:`~scenarios.cli.report` (``report``, ``compare``, ``rerun``,
``study``). Every user error prints one line
``tpinfer-sim: error: ...`` on stderr and exits with code 2.
"""

from __future__ import annotations

import argparse
import sys

from scenarios.cli import data, episode, info, report, sweep
from scenarios.cli.args import PROG, Parser, UsageError
from scenarios.sweep.isolation import Interrupted, describe_base_exception, signals_interrupt
from sim.errors import SimError
from tpinfer import TPInferError, __version__

#: The subcommand families, in the order ``--help`` lists them.
FAMILIES = (episode, data, sweep, info, report)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand."""
    parser = Parser(prog=PROG, description="Task-parameter inference in human-robot interaction, judged by physics.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for family in FAMILIES:
        family.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit status (2 for a user error, 128 + signal when stopped)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    with signals_interrupt():  # SIGTERM as SIGINT: the sweep stops its workers, then says how to resume
        try:
            return int(args.func(args) or 0)
        except KeyboardInterrupt as exc:
            name = exc.name if isinstance(exc, Interrupted) else "SIGINT"
            print(f"{PROG}: interrupted ({name})", file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 130
        except SystemExit as exc:  # argparse exits above; here only user code (a method module) exits
            return fail(UsageError(f"user code called sys.exit ({describe_base_exception(exc)}) while "
                                   f"{args.command} was loading it; a method must not exit"))
        except (TPInferError, OSError, SimError) as exc:
            return fail(exc)


def fail(exc: BaseException) -> int:
    """Print ``exc`` as one line ``tpinfer-sim: error: ...`` on stderr; the exit status 2."""
    msg = " ".join(str(exc).split()) or type(exc).__name__
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    return 2


__all__ = ["PROG", "UsageError", "build_parser", "fail", "main"]
