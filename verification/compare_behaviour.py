"""Show that a refactoring changed no result: the JSON of ``imsc-opt verify ch6 --json``
and ``imsc-opt gap --json`` of two versions of the code agree to the last digit.

Run from the repository root, in the project's virtualenv::

    python verification/compare_behaviour.py --ref 38bac11       # that commit vs this tree
    python verification/compare_behaviour.py --before-dir DIR     # JSON saved by --save
    python verification/compare_behaviour.py --before-tree DIR    # a checked-out tree
    python verification/compare_behaviour.py --save DIR           # save this tree's JSON
    python verification/compare_behaviour.py --save DIR --tree T  # save tree T's JSON

The "before" side is a commit exported with ``git archive`` into a temporary folder (or
JSON files saved earlier); each command runs with that folder as the working directory,
so ``python -m imsc_opt`` imports that version's package.  Timing fields (every
``seconds`` or ``..._seconds`` key, and a wall time ``"0.11 s)"`` inside a check's detail
text) are dropped;
everything else, floats included, must be equal exactly
(JSON keeps ``repr`` of each float: the last digit).  Exit status 0 when every command
agrees, 1 when one differs (the differing paths are listed), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: name -> arguments of ``python -m imsc_opt``
COMMANDS = {
    "verify": ["verify", "ch6", "free", "verification/cases/ch6_report_element.toml",
               "verification/cases/free_fine.toml", "--json"],
    "gap": ["gap", "--json"],
    "gap_free": ["gap", "free", "--json"],
    "gap_beam": ["gap", "beam", "--json"],
}
#: keys whose values are wall-clock times, not results (and every key ending in
#: ``_seconds``, e.g. the gap's ``anatomy_seconds``: :func:`is_timing_key`)
TIMING_KEYS = frozenset({"seconds"})


def is_timing_key(key) -> bool:
    """Whether a JSON key holds a wall time: ``seconds`` or ``..._seconds``."""
    return isinstance(key, str) and (key in TIMING_KEYS or key.endswith("_seconds"))
#: a wall time inside a check's detail text, e.g. "(8676 symmetric sets of 6, 0.11 s)"
TIMING_TEXT = re.compile(r"\b\d+\.\d+ s\)")


def without_timing(obj):
    """The JSON value with every timing key removed, recursively."""
    if isinstance(obj, dict):
        return {k: without_timing(v) for k, v in obj.items() if not is_timing_key(k)}
    if isinstance(obj, list):
        return [without_timing(v) for v in obj]
    if isinstance(obj, str):
        return TIMING_TEXT.sub("<time> s)", obj)
    return obj


def differences(a, b, path: str = "$") -> list[str]:
    """Paths where two JSON values differ (exact equality; a float differs when its last
    digit does)."""
    if type(a) is not type(b):
        return [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, dict):
        out = [f"{path}.{k}: only in {'before' if k in a else 'after'}"
               for k in sorted(set(a) ^ set(b))]
        for k in a:
            if k in b:
                out += differences(a[k], b[k], f"{path}.{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def run_json(cwd: Path, args: list[str]) -> dict:
    """``python -m imsc_opt ARGS`` in ``cwd`` (whose package it imports), parsed."""
    proc = subprocess.run([sys.executable, "-m", "imsc_opt", *args], cwd=cwd,
                          capture_output=True, text=True)
    if proc.returncode not in (0, 1):  # 1: a check failed, still a result to compare
        raise RuntimeError(f"imsc-opt {' '.join(args)} in {cwd} exited {proc.returncode}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout)


def export_ref(ref: str, dest: Path) -> Path:
    """The tree of commit ``ref`` under ``dest`` (``git archive``)."""
    tar = dest / "ref.tar"
    with open(tar, "wb") as fh:
        subprocess.run(["git", "archive", ref], cwd=ROOT, stdout=fh, check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(dest / "tree", filter="data")
    return dest / "tree"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group()
    src.add_argument("--ref", help="git commit of the 'before' version")
    src.add_argument("--before-dir", help="folder of <name>.json saved by --save")
    src.add_argument("--before-tree", help="a checked-out tree of the 'before' version")
    p.add_argument("--save", metavar="DIR", help="write this tree's JSON to DIR and stop")
    p.add_argument("--tree", help="with --save: the tree whose JSON is saved (default: "
                   "this one)")
    args = p.parse_args(argv)
    for opt in ("before_tree", "tree"):
        d = getattr(args, opt)
        if d and not (Path(d) / "imsc_opt" / "__init__.py").is_file():
            p.error(f"--{opt.replace('_', '-')}: {d} is not a tree of imsc_opt "
                    "(no imsc_opt/__init__.py)")
    if args.save:
        out = Path(args.save)
        out.mkdir(parents=True, exist_ok=True)
        tree = Path(args.tree) if args.tree else ROOT
        for name, cmd in COMMANDS.items():
            (out / f"{name}.json").write_text(json.dumps(run_json(tree, cmd), indent=2))
        print(f"saved {', '.join(COMMANDS)} JSON in {out}")
        return 0
    if not (args.ref or args.before_dir or args.before_tree):
        p.error("one of --ref, --before-dir, --before-tree or --save is required")
    with tempfile.TemporaryDirectory() as tmp:
        before = {}
        if args.ref:
            tree = export_ref(args.ref, Path(tmp))
            before = {n: run_json(tree, c) for n, c in COMMANDS.items()}
        elif args.before_tree:
            before = {n: run_json(Path(args.before_tree), c) for n, c in COMMANDS.items()}
        else:
            for n in COMMANDS:
                f = Path(args.before_dir) / f"{n}.json"
                if not f.exists():
                    print(f"compare_behaviour: error: --before-dir: {f} does not exist",
                          file=sys.stderr)
                    return 2
                before[n] = json.loads(f.read_text())
        status = 0
        for name, cmd in COMMANDS.items():
            after = run_json(ROOT, cmd)
            diff = differences(without_timing(before[name]), without_timing(after))
            n_values = len(json.dumps(without_timing(after)).split(","))
            if diff:
                status = 1
                print(f"imsc-opt {' '.join(cmd)}: {len(diff)} DIFFERENCES")
                for d in diff[:50]:
                    print("  " + d)
            else:
                print(f"imsc-opt {' '.join(cmd)}: identical ({n_values} values, timing "
                      "fields excluded)")
    return status


if __name__ == "__main__":
    sys.exit(main())
