"""``python -m nfz``: the ``pavnav`` command line (:mod:`nfz.cli`)."""

import sys

from .cli import main

sys.exit(main())
