"""``python -m decoupled`` is the same as the ``decoupled`` console script."""

import sys

from decoupled.cli import main

sys.exit(main())
