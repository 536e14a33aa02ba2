"""Writing files so that they are complete or absent: a temporary file in the same folder, then a rename.

:func:`atomic_write` writes one file. :class:`StagedOutputs` writes several as one step: each is
written to a temporary file first, and only when every one succeeded are they renamed into
place; on any failure (or an interrupt: Ctrl-C, SIGTERM in the CLI) the temporaries are removed
and no output is written. Inside :func:`guarded_commits` every rename goes through the guard's
section (the CLI's: refuse when a signal came, even one a library swallowed; hold one that comes
while renaming).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path

from .errors import InvalidArgument

__all__ = ["StagedOutputs", "atomic_write", "check_writable", "guarded_commits"]

_COMMIT_SECTION: contextvars.ContextVar[Callable[[], AbstractContextManager[None]] | None] = contextvars.ContextVar(
    "commit_section", default=None
)


@contextlib.contextmanager
def guarded_commits(section: Callable[[], AbstractContextManager[None]]) -> Iterator[None]:
    """While active, every output is renamed into place inside ``section()`` (which may raise to refuse)."""
    token = _COMMIT_SECTION.set(section)
    try:
        yield
    finally:
        _COMMIT_SECTION.reset(token)


def _committing() -> AbstractContextManager[None]:
    section = _COMMIT_SECTION.get()
    return contextlib.nullcontext() if section is None else section()


def check_writable(path: str | Path, option: str = "output") -> Path:
    """Check that ``path`` can be written, before any long work.

    Raises:
        InvalidArgument: the folder is missing or not a folder, the path is a folder, or the
            folder does not accept a new file (read-only, full); the message names ``option``.
    """
    path = Path(path)
    folder = path.parent
    if not folder.is_dir():
        what = "does not exist" if not folder.exists() else "is not a folder"
        raise InvalidArgument(f"{option}: folder '{folder}' {what}")
    if path.is_dir():
        raise InvalidArgument(f"{option}: '{path}' is a folder; give a file name")
    probe = folder / f".{path.name}.{secrets.token_hex(4)}.probe"
    try:
        with open(probe, "xb"):
            pass
    except OSError as exc:
        raise InvalidArgument(f"{option}: cannot write in '{folder}': {exc.strerror}") from None
    finally:
        if probe.exists():
            probe.unlink()
    return path


def _temporary_name(path: Path) -> Path:
    # The suffix is kept so that format-by-extension writers (matplotlib) see the real one.
    return path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")


def atomic_write(path: str | Path, write: Callable[[str], None]) -> Path:
    """Call ``write(temporary_path)``, then rename the temporary file to ``path``.

    Raises:
        InvalidArgument: the folder is missing or the file cannot be written (the message says why).
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InvalidArgument(f"cannot write '{path}': folder '{path.parent}' does not exist")
    if path.is_dir():
        raise InvalidArgument(f"cannot write '{path}': it is a folder")
    tmp = _temporary_name(path)
    try:
        try:
            with open(tmp, "xb"):
                pass
            write(str(tmp))
            with _committing():
                os.replace(tmp, path)
        except OSError as exc:
            raise InvalidArgument(f"cannot write '{path}': {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


class StagedOutputs:
    """Several outputs written as one step: all of them, or none.

    Use as a context manager: :meth:`stage` each output, and on a clean exit they are all
    renamed into place; an exception (including KeyboardInterrupt) discards every one.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []

    def stage(self, path: str | Path, write: Callable[[str], object]) -> None:
        """Write one output to a temporary file beside ``path`` (``write`` gets its name)."""
        path = Path(path)
        tmp = _temporary_name(path)
        self._staged.append((tmp, path))
        token = _COMMIT_SECTION.set(None)  # a writer's own renames into the temporary file are not commits
        try:
            write(str(tmp))
        except OSError as exc:
            raise InvalidArgument(f"cannot write '{path}': {exc.strerror or exc}") from None
        finally:
            _COMMIT_SECTION.reset(token)
        if not tmp.exists():
            raise InvalidArgument(f"cannot write '{path}': nothing was written")

    def commit(self) -> None:
        """Rename every staged file into place."""
        with _committing():
            for tmp, path in self._staged:
                os.replace(tmp, path)
            self._staged.clear()

    def discard(self) -> None:
        """Remove every staged temporary file."""
        for tmp, _ in self._staged:
            if tmp.exists():
                tmp.unlink()
        self._staged.clear()

    def __enter__(self) -> StagedOutputs:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            try:
                self.commit()
            finally:
                self.discard()
        else:
            self.discard()
