"""``scara-pin robots``: the arms of the catalog that load, with their DOF."""

from __future__ import annotations

import argparse

from ..errors import ScaraPinError


def register(sub) -> None:
    """Add the ``robots`` command to the subparsers ``sub``."""
    robots = sub.add_parser("robots", help="list the arms that load, with their DOF")
    robots.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print one line per catalog arm."""
    from ..catalog import CATALOG
    from ..robot import load_robot

    for name, entry in CATALOG.items():
        try:
            robot = load_robot(name)
        except ScaraPinError as exc:
            print(f"{name:<12} does not load: {exc}")
            continue
        print(f"{name:<12} {robot.nv} DOF  {entry.description}")
    return 0
