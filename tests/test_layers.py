"""Imports run one way: down the layers, without cycles.

Every ``import`` of the package is parsed with :mod:`ast` (module-level and function-level
alike), the module graph is built, and these rules are checked:

* no module outside :mod:`imsc_opt.cli` (and ``__main__``) imports from the command line;
* no module imports from a higher layer of :data:`LAYERS`;
* inside :mod:`imsc_opt.optimum`, no module imports from a later stage of its declared
  :data:`~imsc_opt.optimum.STAGES` (:func:`stage_violations`);
* the graph has no cycle;
* no module of the package is longer than :data:`MAX_LINES` lines
  (:func:`oversized`).

A new module belongs to a layer by its longest matching prefix; one that matches none
fails the test, so a new room is placed in the order on purpose.  The same holds for the
stages of the optimum.  Each rule is a function of its inputs (a graph, a stage list, a
folder), and each is shown to catch a planted violation.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "imsc_opt"
#: the longest a module of the package may be (the project's standard)
MAX_LINES = 700

#: the declared layer order, lowest first: a module may import from its own layer and
#: below.  Names are module prefixes under ``imsc_opt`` ("" is the public facade,
#: ``imsc_opt/__init__.py``, which nothing inside the package imports).
LAYERS = [
    ("base", ["errors", "version", "budget", "files", "formatting", "reference", "data",
              "deprecation", "threads", "results", "verify.result"]),
    ("structure", ["structure", "nastran"]),
    ("modal", ["modal", "modal_data", "structure.calibrate"]),
    ("actuators", ["actuators"]),
    ("cases", ["case", "case_file", "cases", "control_setup"]),
    ("laws", ["lqr", "simulate", "closed_loop", "minfuel"]),
    ("transcription", ["transcribe", "optimum"]),
    ("gap", ["gap", "anatomy", "compare", "sweep", "export_control"]),
    ("atlas", ["atlas"]),
    ("sensitivity", ["sensitivity"]),
    ("robust", ["robust"]),
    ("verify", ["verify"]),
    ("report", ["report"]),
    ("cli", ["cli", "__main__"]),
    ("facade", [""]),
]


def _modules() -> dict[str, Path]:
    mods = {}
    for p in ROOT.rglob("*.py"):
        parts = ("imsc_opt",) + p.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    return mods


def _targets(node, module: str, is_package: bool, mods) -> list[str]:
    """The package modules an import statement loads (``from pkg import name`` counts as
    ``pkg.name`` when that is a module, else as ``pkg``)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "imsc_opt"]
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[:len(base) - node.level + 1]
        frm = ".".join(base + ([node.module] if node.module else []))
    else:
        frm = node.module or ""
    if frm.split(".")[0] != "imsc_opt":
        return []
    out = []
    for a in node.names:
        sub = f"{frm}.{a.name}"
        out.append(sub if sub in mods else frm)
    return out


def registered_modules(tree) -> list[str]:
    """The string entries of a module-level ``CHECK_MODULES = [...]`` list literal: the
    check modules :mod:`imsc_opt.verify` imports by name (:func:`importlib.import_module`)
    are imports of it all the same."""
    out = []
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and
                                                t.id == "CHECK_MODULES"
                                                for t in node.targets):
            assert isinstance(node.value, ast.List), "CHECK_MODULES must be a list literal"
            for elt in node.value.elts:
                assert isinstance(elt, ast.Constant) and isinstance(elt.value, str), \
                    "CHECK_MODULES entries must be module names"
                out.append(elt.value)
    return out


def import_graph() -> dict[str, set[str]]:
    """``module -> modules it imports`` over the whole package (every import statement,
    wherever it is in the file, and the check modules :mod:`imsc_opt.verify` registers
    by name, :func:`registered_modules`)."""
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                deps.update(_targets(node, name, path.name == "__init__.py", mods))
        deps.update(registered_modules(tree))
        deps.discard(name)
        unknown = deps - set(mods)
        assert not unknown, f"{name} imports missing modules {sorted(unknown)}"
        graph[name] = deps
    return graph


def layer_of(module: str) -> int:
    rel = module.removeprefix("imsc_opt").removeprefix(".")
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(LAYERS):
        for pre in prefixes:
            hit = rel == pre or (pre and rel.startswith(pre + "."))
            if hit and len(pre) > best_len:
                best, best_len = i, len(pre)
    if best is None:
        pytest.fail(f"module {module} is in no layer of tests/test_layers.py LAYERS")
    return best


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_graph_sees_the_registered_check_modules(graph):
    assert {"imsc_opt.verify.structure_checks", "imsc_opt.sensitivity.checks",
            "imsc_opt.sensitivity.coupled_checks"} <= graph["imsc_opt.verify"]
    tree = ast.parse("CHECK_MODULES = ['imsc_opt.a', 'imsc_opt.b']\nX = ['imsc_opt.c']")
    assert registered_modules(tree) == ["imsc_opt.a", "imsc_opt.b"]


def test_graph_sees_function_level_imports(graph):
    # the entry point imports the LP solver inside functions only: the graph must still see it
    assert "imsc_opt.optimum.lp" in graph["imsc_opt.optimum.entry"]
    assert len(graph) > 60


def test_only_the_command_line_imports_the_command_line(graph):
    bad = [f"{a} -> {b}" for a, deps in graph.items() for b in deps
           if b.startswith("imsc_opt.cli") and not a.startswith("imsc_opt.cli")
           and a != "imsc_opt.__main__"]
    assert not bad, "upward imports from the command line: " + "; ".join(sorted(bad))


def test_nothing_inside_imports_the_facade(graph):
    bad = [a for a, deps in graph.items() if "imsc_opt" in deps]
    assert not bad, f"import the defining module, not the package facade: {sorted(bad)}"


def test_imports_run_down_the_layers(graph):
    bad = [f"{a} ({LAYERS[layer_of(a)][0]}) -> {b} ({LAYERS[layer_of(b)][0]})"
           for a, deps in graph.items() for b in deps if layer_of(b) > layer_of(a)]
    assert not bad, "upward imports: " + "; ".join(sorted(bad))


def test_no_import_cycles(graph):
    # a package's __init__ and its submodules are distinct nodes: an __init__ that
    # re-exports a submodule which imports the __init__ back is a cycle too
    found = cycles(graph)
    assert not found, f"import cycles: {found}"


def test_the_checker_catches_what_it_forbids():
    g = {"imsc_opt.a": {"imsc_opt.b"}, "imsc_opt.b": {"imsc_opt.c"},
         "imsc_opt.c": {"imsc_opt.a"}, "imsc_opt.d": set()}
    assert cycles(g) == [["imsc_opt.a", "imsc_opt.b", "imsc_opt.c"]]
    assert layer_of("imsc_opt.report.render") > layer_of("imsc_opt.gap")
    assert layer_of("imsc_opt.structure.calibrate") > layer_of("imsc_opt.structure.io")
    assert layer_of("imsc_opt.cli.gap_cmd") > layer_of("imsc_opt.report.render")


# ------------------------------------------------------------ the optimum's stages
OPTIMUM = "imsc_opt.optimum"


def stage_of(module: str, stages, package: str = OPTIMUM) -> int | None:
    """Index of ``module``'s stage in ``stages`` (``(name, module names)`` pairs, lowest
    first, names relative to ``package``; a subpackage's modules are in its stage);
    None outside ``package``.  A module of ``package`` in no stage fails the test."""
    if module != package and not module.startswith(package + "."):
        return None
    rel = module.removeprefix(package).removeprefix(".")
    for i, (_, names) in enumerate(stages):
        for name in names:
            if rel == name or (name and rel.startswith(name + ".")):
                return i
    pytest.fail(f"module {module} is in no stage of {package}.STAGES")


def stage_violations(graph: dict[str, set[str]], stages,
                     package: str = OPTIMUM) -> list[str]:
    """The imports inside ``package`` from a later stage than the importer's."""
    bad = []
    for a, deps in sorted(graph.items()):
        sa = stage_of(a, stages, package)
        if sa is None:
            continue
        for b in sorted(deps):
            sb = stage_of(b, stages, package)
            if sb is not None and sb > sa:
                bad.append(f"{a} ({stages[sa][0]}) -> {b} ({stages[sb][0]})")
    return bad


def test_the_optimum_imports_run_down_its_stages(graph):
    from imsc_opt.optimum import STAGES

    bad = stage_violations(graph, STAGES)
    assert not bad, "imports against the optimum's stage order: " + "; ".join(bad)


def test_every_module_of_the_optimum_is_in_a_stage(graph):
    from imsc_opt.optimum import STAGES

    mods = [m for m in graph if m == OPTIMUM or m.startswith(OPTIMUM + ".")]
    assert len(mods) > 15
    for m in mods:
        assert stage_of(m, STAGES) is not None
    declared = {f"{OPTIMUM}.{n}" if n else OPTIMUM for _, names in STAGES for n in names}
    assert declared <= set(graph), f"declared but absent: {sorted(declared - set(graph))}"


def test_the_stage_rule_catches_a_planted_upward_import():
    stages = (("problem", ("problem",)), ("lp", ("lp", "sub")), ("entry", ("entry", "")))
    g = {"pkg.problem": {"pkg.lp"},             # planted: the problem imports an LP
         "pkg.lp": {"pkg.problem", "numpy_like"},
         "pkg.sub.deep": {"pkg.entry"},          # planted: a subpackage imports the entry
         "pkg.entry": {"pkg.lp", "pkg.problem"},
         "pkg": {"pkg.entry"},
         "other.module": {"pkg.entry"}}          # outside the package: not its business
    assert stage_violations(g, stages, "pkg") == [
        "pkg.problem (problem) -> pkg.lp (lp)", "pkg.sub.deep (lp) -> pkg.entry (entry)"]
    del g["pkg.problem"], g["pkg.sub.deep"]
    assert stage_violations(g, stages, "pkg") == []
    with pytest.raises(pytest.fail.Exception, match="pkg.stray is in no stage"):
        stage_of("pkg.stray", stages, "pkg")


# ------------------------------------------------------------ module size
def oversized(root: Path, limit: int = MAX_LINES) -> list[str]:
    """Every ``*.py`` under ``root`` longer than ``limit`` lines, as ``"path: n lines"``."""
    out = []
    for p in sorted(root.rglob("*.py")):
        n = len(p.read_text().splitlines())
        if n > limit:
            out.append(f"{p.relative_to(root)}: {n} lines")
    return out


def test_no_module_is_over_the_size_limit():
    bad = oversized(ROOT)
    assert not bad, f"modules over {MAX_LINES} lines (split them by concern): {bad}"


def test_the_size_rule_catches_a_planted_long_module(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "short.py").write_text("x = 1\n" * MAX_LINES)
    (tmp_path / "pkg" / "long.py").write_text("x = 1\n" * (MAX_LINES + 1))
    (tmp_path / "notes.txt").write_text("x\n" * 5000)          # not a module
    assert oversized(tmp_path) == [f"pkg/long.py: {MAX_LINES + 1} lines"]
