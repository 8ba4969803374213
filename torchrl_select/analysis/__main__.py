"""``python -m torchrl_select.analysis <runs dir>``: analyse a Hydra sweep (see :mod:`.cli`)."""

import sys

from .cli import main

sys.exit(main())
