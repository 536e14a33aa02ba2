"""The ``scara-pin`` command: a thin layer over the library API.

Library errors become one line on stderr and exit code 2; no traceback for bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .errors import ScaraPinError

__all__ = ["main"]


def _cmd_robots(args: argparse.Namespace) -> int:
    from .catalog import CATALOG
    from .robot import load_robot

    for name, entry in CATALOG.items():
        try:
            robot = load_robot(name)
        except ScaraPinError as exc:
            print(f"{name:<12} does not load: {exc}")
            continue
        print(f"{name:<12} {robot.nv} DOF  {entry.description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scara-pin`` (all subcommands)."""
    parser = argparse.ArgumentParser(
        prog="scara-pin", description="Sliding-mode control of robot arms on Pinocchio (Mendes et al. 2002)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    robots = sub.add_parser("robots", help="list the arms that load, with their DOF")
    robots.set_defaults(func=_cmd_robots)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ScaraPinError as exc:
        print(f"scara-pin: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
