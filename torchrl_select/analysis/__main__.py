"""``python -m torchrl_select.analysis <command> ...``: see :mod:`.cli`."""

from .cli import main

raise SystemExit(main())
