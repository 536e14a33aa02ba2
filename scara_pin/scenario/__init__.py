"""A scenario: everything that defines a run (see :mod:`.model`)."""

from .model import *  # noqa: F403
from .model import __all__  # noqa: F401
