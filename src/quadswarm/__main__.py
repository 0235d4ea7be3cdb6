"""``python -m quadswarm``: the command line (:mod:`quadswarm.cli`)."""

import sys

from .cli import main

sys.exit(main())
