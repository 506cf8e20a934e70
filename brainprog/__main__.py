"""``python -m brainprog``."""

import sys

from brainprog.cli import main

sys.exit(main())
