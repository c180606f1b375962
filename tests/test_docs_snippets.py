"""The Python snippets of the user guide run as shown, taken from the pages themselves (so
a page and its test cannot drift), and give what the page says they give.

* ``docs/guide/python.rst``, the python-control example: ``control.lqr`` on the
  documented design plant returns imsc_opt's IMSC gains (closed form (3.11) through
  ``C^-1``) to rounding, and the closed loop is built;
* the same page's first snippet: the calls it shows exist and return what it prints.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guide" / "python.rst"
#: control.lqr's Riccati solution against the closed form: measured 1.4e-14 on ch6 (a
#: backward-stable ARE solver on a 12-state problem); the damped plant gives 5.6e-2
LQR_RTOL = 1e-10


def code_blocks(text: str) -> list[str]:
    """The ``.. code-block:: python`` blocks of a reST page, dedented, in order."""
    out = []
    for m in re.finditer(r"^\.\. code-block:: python\n\n((?:   .*\n|\n)+)", text, re.M):
        out.append("\n".join(ln[3:] for ln in m.group(1).splitlines()).strip() + "\n")
    return out


def _section(text: str, label: str) -> str:
    return text.split(f".. _{label}:", 1)[1]


def _run(code: str) -> tuple[dict, str]:
    namespace: dict = {"__name__": "__snippet__"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(PAGE), "exec"), namespace)  # noqa: S102
    return namespace, out.getvalue()


def test_code_blocks_are_found():
    text = "x\n\n.. code-block:: python\n\n   a = 1\n\n   b = a + 1\n\ny\n"
    assert code_blocks(text) == ["a = 1\n\nb = a + 1\n"]


def test_the_python_control_example_gives_the_imsc_gains():
    from imsc_opt.export_control import imsc_gain

    [code, *_] = code_blocks(_section(PAGE.read_text(), "python-control-example"))
    assert "structural_damping=0.0" in code  # the example says which plant it designs on
    ns, printed = _run(code)
    setup, design, K = ns["setup"], ns["design"], ns["K"]
    K_ref = imsc_gain(setup, design, setup.c)  # computed here, not taken from the snippet
    assert K.shape == K_ref.shape == (6, 12)  # "the six controlled modes"
    assert "(0.05 on ``ch6``)" in PAGE.read_text() and setup.case.structural_damping == 0.05
    assert np.abs(K - K_ref).max() <= LQR_RTOL * np.abs(K_ref).max()
    assert printed.startswith("control.lqr against imsc_opt: ")
    assert float(printed.split(": ")[1]) <= LQR_RTOL
    loop = ns["loop"]
    assert loop.nstates == 2 * setup.modal.n_modes


def test_the_comparison_would_catch_a_damped_design_plant():
    """The snippet with the case's damping on the design plant (what an example without
    ``structural_damping=0.0`` gave before the design plant became undamped by default):
    the gains are several per cent off, far beyond the tolerance, and lqr_weights refuses
    the plant."""
    from imsc_opt.errors import InputError

    [code, *_] = code_blocks(_section(PAGE.read_text(), "python-control-example"))
    planted = code.replace("structural_damping=0.0", "structural_damping=0.05")
    assert planted != code
    with pytest.raises(InputError, match="^plant: expected the undamped"):
        _run(planted)


@pytest.mark.slow
def test_the_first_python_snippet_runs():
    """The page's first snippet (it solves the certified gap): the calls exist
    and the plan and the gap are those of ``imsc-opt minfuel`` and ``imsc-opt gap``."""
    import imsc_opt

    [code, *_] = code_blocks(PAGE.read_text())
    ns, printed = _run(code)
    plan, gap = ns["plan"], ns["gap"]
    ref = imsc_opt.elastic_plan((0.1, 0.3), 2.0, 1.0, 5.0)
    assert plan.fuel == ref.fuel and gap.certified
    assert abs(gap.ratio - gap.J_imsc / gap.J_global) <= 1e-12 * gap.ratio
    lines = printed.splitlines()
    assert len(lines) == 2 and float(lines[1].split()[-1]) == gap.ratio
