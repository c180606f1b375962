"""The public API: ``imsc_opt`` exports the calls the README and the user guide name,
lazily."""

from __future__ import annotations

import importlib
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import imsc_opt

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _is_module(dotted: str) -> bool:
    try:
        return importlib.util.find_spec(dotted) is not None
    except ModuleNotFoundError:  # the parent is a plain module
        return False


def test_every_exported_name_is_the_defining_modules_object():
    for name, module in imsc_opt._API.items():
        assert getattr(imsc_opt, name) is getattr(importlib.import_module(module), name), name


def _named(text: str) -> set[str]:
    """The dotted ``imsc_opt...`` names of ``text`` followed by ``(`` or a backquote."""
    return set(re.findall(r"(imsc_opt(?:\.[A-Za-z_]+)+)(?:\(|`)", text))


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        if _is_module(".".join(parts[:k])):
            obj = importlib.import_module(".".join(parts[:k]))
            try:
                for attr in parts[k:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                return False
            return True
    return False


def test_the_calls_the_readme_names_are_exported():
    """Every call the README names (``imsc_opt.optimality_gap("ch6")``, ...) is exported by
    the package itself, and the README names the main ones."""
    # a dotted name that is a module is a module reference, not a call
    named = {d.rpartition(".")[2] for d in _named(README.read_text()) if not _is_module(d)}
    assert {"optimality_gap", "modal_lqr", "elastic_plan", "load_model", "run_sweep"} <= named
    missing = sorted(n for n in named if n not in imsc_opt.__all__)
    assert not missing, f"README names calls the package does not export: {missing}"


def test_the_names_the_guide_pages_give_exist():
    """Every ``imsc_opt.…`` name a user-guide page gives (a module, a function, a
    constant) is one the package has, so a renamed call cannot leave a page behind."""
    pages = sorted((ROOT / "docs" / "guide").glob("*.rst"))
    assert len(pages) >= 7
    stale = sorted(f"{p.name}: {d}" for p in pages for d in _named(p.read_text())
                   if not _resolves(d))
    assert not stale, stale
    assert not _resolves("imsc_opt.gap.no_such_call")  # the check can fail


def test_an_unknown_name_is_an_attribute_error():
    try:
        imsc_opt.no_such_call  # noqa: B018
    except AttributeError as exc:
        assert "no_such_call" in str(exc)
    else:
        raise AssertionError("imsc_opt.no_such_call resolved")


def test_import_loads_nothing_heavy():
    code = ("import sys, imsc_opt; print(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('imsc_opt', 'numpy', 'scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.strip()
    assert out == "['imsc_opt', 'imsc_opt.version']"


def test_no_exported_name_is_a_submodule_name():
    # importing the submodule would rebind the package attribute to the module
    clash = sorted(n for n in imsc_opt._API if _is_module(f"imsc_opt.{n}"))
    assert not clash, f"exported names that are also submodules: {clash}"
