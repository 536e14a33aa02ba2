"""The ``scara-pin`` command: a thin layer over the library API.

One module per command (``simulate``, ``compare``, ``montecarlo``, ``tune``, ``identify``, ``view``,
``robots``, ``ros_controller``, ``ros_sim``), each with its ``register(sub)`` and ``run(args)``; the option
groups they share are in :mod:`.options`, the files they write in :mod:`.outputs`. Library errors
become one line on stderr and exit code 2; no traceback for bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from ..errors import ScaraPinError
from ..files import guarded_commits
from . import compare, identify, montecarlo, robots, ros_controller, ros_sim, simulate, tune, view
from .signals import SignalGuard, Stopped

__all__ = ["build_parser", "run"]


class _OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        """Print ``message`` on one line and exit 2."""
        self.exit(2, f"scara-pin: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scara-pin`` (all subcommands)."""
    parser = _OneLineParser(
        prog="scara-pin", description="Sliding-mode control of robot arms on Pinocchio (Mendes et al. 2002)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (robots, simulate, compare, montecarlo, tune, identify, ros_controller, ros_sim, view):
        command.register(sub)
    return parser


def run(argv: Sequence[str] | None, guard: SignalGuard) -> int:
    """Run the command line under ``guard`` (:func:`scara_pin.cli.main` caught the signals before importing this).

    Returns the exit code: 2 for bad input, 128 + the signal's number when stopped.
    """
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, or a usage error already printed on one line
            return int(exc.code or 0)
        with guarded_commits(guard.committing):
            code = int(args.func(args))
        guard.check()  # a signal a library swallowed: the run is not what was asked for
        return code
    except (ScaraPinError, argparse.ArgumentTypeError) as exc:
        print(f"scara-pin: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Stopped) as stop:
        return guard.report(stop)
    except BrokenPipeError:  # `scara-pin ... | head`: the reader left; not an error of ours
        sys.stdout = open(os.devnull, "w")
        return 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
