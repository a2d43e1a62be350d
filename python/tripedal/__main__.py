"""``python -m tripedal``: the ``tripedal`` command."""

import sys

from .cli import main

sys.exit(main())
