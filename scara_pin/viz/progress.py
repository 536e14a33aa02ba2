"""A long search's progress on the terminal: a tqdm bar where one can be drawn, else a line every few seconds.

:class:`SearchProgress` is the ``progress`` callback of
:func:`~scara_pin.identification.design_excitation` (and of
:func:`~scara_pin.identification.identify`), which calls it with ``(evaluations, best condition
number)`` every 100 candidates::

    with SearchProgress(3000) as progress:
        result = identify(robot, plant, progress=progress, design_options={"max_evaluations": 3000})
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import IO, Any

from ..errors import InvalidArgument, MissingDependency
from ..robot import is_real_number

__all__ = ["SearchProgress"]


class SearchProgress:
    """Show a search's progress: ``progress(evaluations, condition)`` as a tqdm bar or as lines.

    The bar needs tqdm (``pip install 'scara_pin[study]'``) and a terminal: in a file or a pipe
    (a CI log) a bar's carriage returns garble the output, so there the display is one line
    every ``interval`` seconds, ``excitation search: 1200/3000 candidates, best condition number
    8.21 (4 s)``, and a last one on :meth:`close`.

    Args:
        total: the search's budget of candidates (``max_evaluations``), >= 1.
        label: what is searched, at the start of each line.
        stream: where to write (default :data:`sys.stderr`, looked up when first written to).
        interval: seconds between two lines [s], >= 0 (0: a line at each call).
        bar: True (a tqdm bar), False (lines), None (a bar where tqdm is installed and the stream is a
            terminal, else lines).
        clock: the time source [s] (monotonic).

    Raises:
        InvalidArgument: a total or interval out of range.
        MissingDependency: ``bar=True`` without tqdm.
    """

    def __init__(
        self,
        total: int,
        *,
        label: str = "excitation search",
        stream: IO[str] | None = None,
        interval: float = 5.0,
        bar: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if isinstance(total, bool) or not isinstance(total, int) or total < 1:
            raise InvalidArgument(f"total must be a whole number >= 1 (the search's budget), got {total!r}")
        if not (is_real_number(interval) and 0 <= interval < math.inf):
            raise InvalidArgument(f"interval must be a finite number >= 0 [s], got {interval!r}")
        self.total = total
        self.label = label
        self.interval = float(interval)
        self._stream = stream
        self._clock = clock
        self._started = self._last_line = clock()
        self.evaluations = 0
        self.condition = math.nan
        self._written = 0  # the evaluations the last line showed
        self._bar: Any = None
        self._closed = False
        if bar is None:
            bar = _tqdm_installed() and _is_terminal(self.stream)
        if bar:
            try:
                from tqdm import tqdm
            except ImportError:
                raise MissingDependency("a progress bar needs tqdm; pip install 'scara_pin[study]'") from None
            self._bar = tqdm(total=total, desc=label, unit="candidate", file=self.stream, dynamic_ncols=True)

    @property
    def stream(self) -> IO[str]:
        """Where the display goes."""
        return sys.stderr if self._stream is None else self._stream

    @property
    def uses_bar(self) -> bool:
        """Whether the display is a tqdm bar."""
        return self._bar is not None

    def __call__(self, evaluations: int, condition: float) -> None:
        """Report ``evaluations`` candidates done so far and the best condition number found."""
        self.evaluations, self.condition = int(evaluations), float(condition)
        if self._bar is not None:
            self._bar.update(max(self.evaluations - self._bar.n, 0))
            self._bar.set_postfix_str(f"best condition number {self.condition:.3g}", refresh=False)
            return
        now = self._clock()
        if now - self._last_line >= self.interval:
            self._line(now)

    def _line(self, now: float) -> None:
        self.stream.write(
            f"{self.label}: {self.evaluations}/{self.total} candidates, best condition number "
            f"{self.condition:.3g} ({now - self._started:.0f} s)\n"
        )
        self.stream.flush()
        self._last_line, self._written = now, self.evaluations

    def close(self) -> None:
        """End the display: close the bar, or write the last count if no line showed it yet."""
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif self.evaluations > self._written:
            self._line(self._clock())

    def __enter__(self) -> SearchProgress:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def _tqdm_installed() -> bool:
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def _is_terminal(stream: IO[str]) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())
