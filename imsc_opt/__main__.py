"""``python -m imsc_opt`` is the ``imsc-opt`` command."""

from imsc_opt.cli import main

raise SystemExit(main())
