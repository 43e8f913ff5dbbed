"""``python -m skfem_reissner``: the command line (see :mod:`skfem_reissner.cli`)."""

import sys

from .cli import main

sys.exit(main())
