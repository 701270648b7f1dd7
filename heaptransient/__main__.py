"""``python -m heaptransient …`` is the ``heaptransient`` command."""

import sys

from heaptransient.cli import main

sys.exit(main())
