"""A fixed-base arm in Pinocchio: loading, joint coordinates, limits and rigid-body dynamics (see :mod:`.model`)."""

from .model import *  # noqa: F403
from .model import __all__, is_real_number  # noqa: F401
