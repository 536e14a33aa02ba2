"""``python -m scara_pin.cli``: the ``scara-pin`` command."""

import sys

from . import main

sys.exit(main())
