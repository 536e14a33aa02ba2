"""The ``scara-pin`` command (see :mod:`.app`)."""

from .app import main

__all__ = ["main"]
