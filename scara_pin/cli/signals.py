"""Signals for the whole command: Ctrl-C, SIGTERM and SIGHUP stop it, at any moment, with nothing written.

A signal unwinds the command (:class:`Interrupted`, a ``KeyboardInterrupt``, for SIGINT;
:class:`Stopped` for the others),
so temporary files and servers are cleaned up. It is also remembered: a library that swallows the
exception (trimesh's optional imports catch ``BaseException``, and the robot loader imports it) no
longer lets the run finish and write its files: every commit of an output checks first
(:func:`scara_pin.files.guarded_commits`), and the command checks again before it returns. While
outputs are being renamed into place a signal waits (no half-committed set), and the command then
says they were written.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["Interrupted", "SignalGuard", "Stopped", "acknowledge"]


class Stopped(BaseException):
    """SIGTERM or SIGHUP arrived: unwinds like Ctrl-C, so temporary files and servers are cleaned up."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, as the command raises it.

    A subclass, because CPython 3.11 marks an exact ``KeyboardInterrupt`` that leaves an ``exec`` of a
    string (a dataclass being made, say) as unhandled, and at exit kills itself with SIGINT even
    after the command handled it (exit code -2 instead of 130 in about a third of ``python -m`` runs).
    """


_ACTIVE: list[SignalGuard] = []  # the guard of the command running in this process (signals are per process)


class SignalGuard:
    """SIGINT, SIGTERM and SIGHUP turned into exceptions that are remembered (see the module docstring).

    Attributes:
        received: the first signal that came (its number), or None.
        committed: True once an output was renamed into place.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self.committed = False
        self._deferring = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> SignalGuard:
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            number = getattr(signal, name, None)
            if number is None:
                continue
            try:
                self._previous[number] = signal.signal(number, self._handle)
            except ValueError:  # not the main thread: leave signals alone
                pass
        _ACTIVE.append(self)
        return self

    def __exit__(self, *exc) -> None:
        _ACTIVE.remove(self)
        for number, handler in self._previous.items():
            signal.signal(number, handler)  # type: ignore[arg-type]

    def _handle(self, signum: int, frame) -> None:
        if self.received is None:
            self.received = signum
        if not self._deferring:
            raise self.exception()

    def exception(self) -> BaseException:
        """What the remembered signal raises: :class:`Interrupted` for SIGINT, :class:`Stopped` for the others."""
        assert self.received is not None  # only called once a signal came
        return Interrupted() if self.received == signal.SIGINT else Stopped(self.received)

    def check(self) -> None:
        """Raise again for a signal that came (a library may have swallowed its first raise)."""
        if self.received is not None:
            raise self.exception()

    @contextlib.contextmanager
    def committing(self) -> Iterator[None]:
        """Around renaming outputs into place: refuse if a signal came; hold one that comes during it."""
        self.check()
        self._deferring = True
        try:
            yield
            self.committed = True
        finally:
            self._deferring = False

    def report(self, stop: BaseException) -> int:
        """One line on stderr for the signal that stopped the command; its exit code, 128 + the signal's number."""
        import sys

        signum = stop.signum if isinstance(stop, Stopped) else signal.SIGINT
        what = "interrupted" if signum == signal.SIGINT else f"stopped by {signal.Signals(signum).name}"
        done = "its outputs had been written (they are complete)" if self.committed else "nothing was written"
        print(f"scara-pin: {what}; {done}", file=sys.stderr)
        return 128 + signum

    def forget(self) -> None:
        """The signal was the way the command was meant to end (a live viewer's Ctrl-C): not an interruption."""
        self.received = None


def acknowledge() -> None:
    """Forget the signal the running command's guard remembered (see :meth:`SignalGuard.forget`)."""
    for guard in _ACTIVE:
        guard.forget()
