"""``python -m heaptransient …`` is the ``heaptransient`` command."""

import sys

from .cli import main

sys.exit(main())
