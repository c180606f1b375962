"""``python -m imsc_opt`` is the ``imsc-opt`` command."""

from imsc_opt.cli import main

if __name__ == "__main__":  # importing the module (documentation tools do) runs nothing
    raise SystemExit(main())
