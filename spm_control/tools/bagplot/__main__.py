"""``python -m spm_control.tools.bagplot``: the ``plot`` executable."""
from .cli import main

raise SystemExit(main())
