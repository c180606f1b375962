"""The shared assertion of the refusal tests: one CLI run, refused with exit 2 and one
line naming the input, early (before the work the input would cost)."""

from __future__ import annotations

import time

from imsc_opt.cli import main


def one_line_error(capsys, argv, *needles, seconds=1.5):
    """Run ``main(argv)``; assert exit 2, a single stderr line without a traceback that
    contains every needle, within ``seconds`` (far below the refused work: minutes or
    more, so a noisy machine cannot make a late refusal look early).  Returns the line."""
    t0 = time.perf_counter()
    status = main(argv)
    dt = time.perf_counter() - t0
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    assert dt < seconds, f"{argv}: refused after {dt:.2f} s (validated after the work?)"
    return err
