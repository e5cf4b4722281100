"""``python -m spm_control.tools.tune``: the ``tune`` executable."""
from .cli import main

raise SystemExit(main())
