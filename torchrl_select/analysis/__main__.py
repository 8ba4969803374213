"""``python -m torchrl_select.analysis <command> ...``: see :mod:`.cli`."""

import sys

from .cli import main

sys.exit(main())
