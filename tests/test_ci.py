"""``.ci/run``: its main step is the README's test command, and the permission tests it
runs again as an unprivileged user are the ones marked ``permissions``."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_test_command() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    setup = text.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", setup, flags=re.S)
    [cmd] = [b.strip() for b in blocks if "pytest" in b]
    return cmd


def test_ci_main_step_is_the_readme_test_command():
    lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    marker = next(i for i, ln in enumerate(lines) if "README test command" in ln)
    assert lines[marker + 1] == _readme_test_command()
    assert ".ci/permission_tests" in lines[marker + 2:]


def test_ci_runs_the_permission_tests_that_exist():
    """``.ci/permission_tests`` selects ``-m permissions`` in the files it names; those
    files hold every test so marked (``@permissions(...)`` or ``mark.permissions``), at
    least one."""
    script = (ROOT / ".ci" / "permission_tests").read_text(encoding="utf-8")
    assert "-m permissions" in script
    named = set(re.findall(r"tests/\S+\.py", script))
    marked = {f"tests/{p.name}" for p in (ROOT / "tests").glob("test_*.py")
              if re.search(r"@permissions\(|mark\.permissions", p.read_text(encoding="utf-8"))}
    marked.discard("tests/test_ci.py")
    assert marked and marked <= named, (marked, named)
