"""Parsers of option values: numbers, per-joint lists, tool points, names and scales.

Each raises :class:`argparse.ArgumentTypeError`, which the command prints as its one error line.
"""

from __future__ import annotations

import argparse


def parse_numbers(text: str) -> float | list[float]:
    """A scalar or a comma-separated list of per-joint numbers."""
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or comma-separated numbers, got '{text}'") from None
    return values[0] if len(values) == 1 else values


def parse_point(text: str) -> list[float]:
    """``--tool-pose X,Y[,Z]`` [m]."""
    values = parse_numbers(text)
    if not isinstance(values, list) or len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(f"a tool pose is X,Y or X,Y,Z [m], got '{text}'")
    return values


def parse_names(text: str) -> list[str]:
    """Comma-separated names, blanks dropped."""
    return [part.strip() for part in text.split(",") if part.strip()]


def parse_scales(text: str) -> list[float]:
    """A number or comma-separated numbers, as a list."""
    values = parse_numbers(text)
    return values if isinstance(values, list) else [values]


def parse_speed_scales(text: str) -> list[float]:
    """``--speed-scale``: finite numbers > 0, comma-separated."""
    from ..trajectories.scaled import MAX_SPEED_SCALE

    values = parse_scales(text)
    bad = [v for v in values if not (0 < v <= MAX_SPEED_SCALE)]
    if bad:
        raise argparse.ArgumentTypeError(
            f"speed scales must be finite numbers > 0 and <= {MAX_SPEED_SCALE:g} (1 = the move as planned), "
            f"got '{text}'"
        )
    return values
