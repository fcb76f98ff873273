"""``python -m mjchain``."""

import sys

from .cli import main

sys.exit(main())
