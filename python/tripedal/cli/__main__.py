"""``python -m tripedal.cli``: the ``tripedal`` command."""

import sys

from . import main

sys.exit(main())
