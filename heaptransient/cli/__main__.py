"""``python -m heaptransient.cli``: the command line (as ``python -m heaptransient``)."""

import sys

from heaptransient.cli import main

sys.exit(main())
