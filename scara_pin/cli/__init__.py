"""The ``scara-pin`` command (see :mod:`.app`).

This module stays light (the standard library only) so that Ctrl-C, SIGTERM and SIGHUP are caught
before the command's imports: a signal while they run is one line and 128 + its number, not a
traceback (see :mod:`.signals`).
"""

from __future__ import annotations

import signal
from collections.abc import Sequence

from .signals import SignalGuard, Stopped

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input, 128 + the signal's number when stopped)."""
    guard = SignalGuard()
    with guard:
        try:
            from .app import run
        except (KeyboardInterrupt, Stopped) as stop:
            return guard.report(stop)
        code = run(argv, guard)
    if argv is None:  # the process ends now: a late Ctrl-C has nothing left to stop, and must not print a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code
