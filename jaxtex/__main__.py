"""`python -m jaxtex`: the command line (`jaxtex.cli`)."""

import sys

from .cli import main

sys.exit(main())
