"""The files a command writes: checked before the run, written all or none after it, and the live viewer."""

from __future__ import annotations

import argparse
import os
import sys

from .signals import Stopped, acknowledge

OUTPUTS = (
    ("out", (".npz",)),
    ("csv", (".csv",)),
    ("plot", (".png", ".svg", ".pdf")),
    ("html", (".html",)),
)


def check_outputs(args: argparse.Namespace, outputs=OUTPUTS) -> None:
    """Reject outputs that cannot be written before the run, so a long run never ends in a write error.

    Args:
        args: the command's options.
        outputs: ``(option, suffixes)`` of the files the command writes (default: a run's, :data:`OUTPUTS`).
    """
    from pathlib import Path

    from ..errors import InvalidArgument, MissingDependency
    from ..files import check_writable

    seen: dict[Path, str] = {}
    for option, suffixes in outputs:
        value = getattr(args, option, None)
        if value is None:
            continue
        path = Path(value)
        if path.suffix.lower() not in suffixes:
            raise InvalidArgument(f"--{option} must end in {' or '.join(suffixes)}, got '{value}'")
        check_writable(path, f"--{option}")
        resolved = path.resolve()
        if resolved in seen:
            raise InvalidArgument(f"--{option} and --{seen[resolved]} name the same file '{value}'")
        seen[resolved] = option
    # Optional dependencies are checked before a long run, not after it.
    for needed, module, extra in (
        (getattr(args, "plot", None), "matplotlib", "plot"),
        (getattr(args, "html", None) or getattr(args, "view", False), "meshcat", "viz"),
    ):
        if needed:
            try:
                __import__(module)
            except ImportError:
                raise MissingDependency(f"{module} is not installed; pip install 'scara_pin[{extra}]'") from None


def write_outputs(args: argparse.Namespace, result, robot=None) -> None:
    """Every file output the options ask for, all or none (see :class:`scara_pin.files.StagedOutputs`)."""
    from ..files import StagedOutputs
    from ..results import save_csv, save_npz

    wanted = [(option, getattr(args, option, None)) for option, _ in OUTPUTS]
    if not any(path for _, path in wanted):
        return
    with StagedOutputs() as outputs:
        for option, path in wanted:
            if not path:
                continue
            if option == "out":
                outputs.stage(path, lambda tmp: save_npz(result, tmp))
            elif option == "csv":
                outputs.stage(path, lambda tmp: save_csv(result, tmp))
            elif option == "plot":
                from ..viz import plot_result

                outputs.stage(path, lambda tmp: plot_result(result, tmp, robot=robot))
            else:
                from ..viz import export_html, robot_for_result

                drawn = robot if robot is not None else robot_for_result(result)

                def page(tmp: str, drawn=drawn) -> None:
                    export_html(result, drawn, tmp)

                outputs.stage(path, page)
    for option, path in wanted:
        if path:
            wrote(path, OUTPUT_NAMES[option])


OUTPUT_NAMES = {"out": "result", "csv": "time series", "plot": "figure", "html": "playback page"}


def wrote(path, what: str) -> None:
    """One line on stderr saying where an output went (stdout stays the summary or the JSON)."""
    from pathlib import Path

    print(f"scara-pin: wrote {what} {Path(path).resolve()}", file=sys.stderr)


def live_view(args: argparse.Namespace, result, robot=None) -> None:
    """Serve the run in a live meshcat viewer until Ctrl-C, SIGTERM, SIGHUP or --view-seconds."""
    if not getattr(args, "view", False):
        return
    import time

    from ..viz import TrackingScene, robot_for_result

    scene = TrackingScene(robot if robot is not None else robot_for_result(result))
    try:
        scene.show_result(result)
        print(f"meshcat: {scene.url} (localhost only; Ctrl-C to stop)", file=sys.stderr, flush=True)
        print(
            "meshcat: the arm follows the run, the teal ghost the reference; tool path: orange line actual, "
            "blue dots desired",
            file=sys.stderr,
            flush=True,
        )
        deadline = None if args.view_seconds is None else time.monotonic() + args.view_seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1)
    except (KeyboardInterrupt, Stopped):  # the way a live viewer is meant to end
        acknowledge()  # not an interruption of the command
        print("meshcat: viewer stopped", file=sys.stderr)
    finally:
        scene.close()


def check_ros_outputs(args: argparse.Namespace) -> None:
    """The ROS commands' ``--out`` and ``--timing``: .npz files that can be written, not the same one."""
    from ..errors import InvalidArgument
    from ..files import check_writable

    for option in ("out", "timing"):
        value = getattr(args, option)
        if value is None:
            continue
        if not value.lower().endswith(".npz"):
            raise InvalidArgument(f"--{option} must end in .npz, got '{value}'")
        check_writable(value, f"--{option}")
    if args.out and args.timing and os.path.realpath(args.out) == os.path.realpath(args.timing):
        raise InvalidArgument(f"--out and --timing name the same file '{args.out}'")
