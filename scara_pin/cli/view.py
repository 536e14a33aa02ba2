"""``scara-pin view``: replay a saved run in meshcat, live or as a playback page."""

from __future__ import annotations

import argparse

from .options import add_visual_options
from .outputs import check_outputs, live_view, write_outputs


def register(sub) -> None:
    """Add the ``view`` command to the subparsers ``sub``."""
    view = sub.add_parser("view", help="replay a saved run in meshcat (live, or as a playback page)")
    view.add_argument("result", metavar="RUN.npz", help="a result saved by `simulate --out`")
    add_visual_options(view, live_flag=True)
    view.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Show or export the saved run."""
    from ..results import load_result

    args.out = args.csv = args.plot = None
    check_outputs(args)
    result = load_result(args.result)
    args.view = not args.html or args.view
    write_outputs(args, result)
    live_view(args, result)
    return 0
