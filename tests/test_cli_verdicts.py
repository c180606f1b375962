"""Answers first: every command's human output starts with its verdict, one line built
from the result's own numbers; one ``--quiet`` on every command; a reader closing the
pipe early ends the command cleanly (exit 141, no traceback)."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from imsc_opt.cli import BROKEN_PIPE, COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def human_and_json(capsys, argv):
    """The first line of the human output, and the ``--json`` document, of one command."""
    assert main([*argv, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert main([*argv, "--json", "--quiet"]) == 0
    return out.splitlines()[0], json.loads(capsys.readouterr().out)


#: fast commands: (module, argv, the kind argument of minfuel's verdict, JSON keys whose
#: values the verdict must print)
FAST = [
    ("modes", ["modes"], None, ()),
    ("modes", ["modes", "free"], None, ()),
    ("actuators", ["actuators"], None, ("rank",)),
    ("lqr", ["lqr"], None, ("fuel",)),
    ("lqr", ["lqr", "--omega", "2,3", "--rho", "4"], None, ()),
    ("minfuel", ["minfuel"], "case", ("fuel", "horizon")),
    ("minfuel", ["minfuel", "--omega", "3", "--x0", "-0.5", "0.2", "--bound", "1",
                 "--horizon", "4"], "mode", ("fuel", "infimum_fuel", "final_time")),
    ("minfuel", ["minfuel", "--table-6-2"], "table", ()),
    ("gap", ["gap", "--steps", "400", "--no-anatomy"], None, ()),
]


@pytest.mark.parametrize("module,argv,kind,keys", FAST, ids=[" ".join(f[1]) for f in FAST])
def test_first_line_is_the_verdict_of_the_json_result(capsys, module, argv, kind, keys):
    """The first line equals the command's ``verdict`` of its own ``--json`` result, and
    prints that result's numbers."""
    from imsc_opt.formatting import fmt

    first, rep = human_and_json(capsys, argv)
    mod = importlib.import_module(f"imsc_opt.cli.{module}_cmd")
    assert first == (mod.verdict(rep) if kind is None else mod.verdict(rep, kind))
    for k in keys:
        assert fmt(rep[k]) in first, (k, rep[k], first)


def test_compare_solvers_verdict_is_of_its_run(capsys, monkeypatch):
    """Times differ between runs: the verdict is checked against the run that printed it."""
    from imsc_opt.cli import compare_solvers_cmd as cmd

    seen = []

    def recorded(*a, **k):
        seen.append(real(*a, **k))
        return seen[-1]

    real = cmd.compare_solvers
    monkeypatch.setattr(cmd, "compare_solvers", recorded)
    assert main(["compare-solvers", "--steps", "200,400", "--solvers", "highs", "--repeats",
                 "1", "--quiet"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    rep = seen[0]
    assert first == cmd.verdict(rep)
    assert f"certified optimum {rep['reference']['fuel']:.10g} lbf s" in first
    best = min(rep["rows"], key=lambda r: r["error"])
    assert f"most accurate highs at K = {best['steps']}" in first
    assert f"relative error {best['error']:.1e}" in first


def test_the_gap_verdict_carries_the_results_numbers(capsys, monkeypatch):
    """The example line of the issue, from the result: ratio, the two fuels and the
    certificate's width; planting other values in the result changes the line (the
    numbers are the result's, not literals)."""
    _, rep = human_and_json(capsys, ["gap", "--steps", "400", "--no-anatomy"])
    from imsc_opt.cli import gap_cmd

    line = gap_cmd.verdict(rep)
    assert line.startswith(f"IMSC spends {rep['ratio']:.3g}x the certified minimum fuel")
    assert f"J_imsc {rep['J_imsc']:.4g} vs J_global {rep['J_global']:.5g} lbf s" in line
    assert f"interval {rep['certificate_gap']:.1e}" in line
    planted = {**rep, "ratio": 9.87, "J_imsc": 4.321, "J_global": 0.43777,
               "certificate_gap": 3.3e-7}
    monkeypatch.setattr(gap_cmd, "gap_report", lambda *a, **k: planted)
    assert main(["gap", "--quiet"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == ("IMSC spends 9.87x the certified minimum fuel (J_imsc 4.321 vs "
                     "J_global 0.43777 lbf s, interval 3.3e-07)")
    monkeypatch.setattr(gap_cmd, "gap_report", lambda *a, **k: {**planted,
                                                                "certified": False})
    assert main(["gap", "--quiet"]) == 0
    assert "NOT certified" in capsys.readouterr().out.splitlines()[0]


def test_verdicts_of_result_objects_print_their_numbers():
    """place, sweep, atlas, report, calibrate and verify build their verdicts from the
    result: planted values appear, and a failure reads as one."""
    from imsc_opt.cli import (
        atlas_cmd,
        calibrate_cmd,
        place_cmd,
        report_cmd,
        sweep_cmd,
        verify_cmd,
    )

    r = SimpleNamespace(objective="imsc", case="ch6", actuators="a;b", value=1.234567,
                        proven_optimal=True, n_sets=321, report_value=2.0, saving=0.4321)
    assert place_cmd.verdict(r) == ("best imsc placement on ch6: a;b, 1.23457 lbf s (proven "
                                    "optimal, 321 sets); it saves 43.2 % against the "
                                    "case's placement")
    r.objective, r.proven_optimal, r.report_value = "tmin", False, None
    assert "1.23457 s (not proven optimal" in place_cmd.verdict(r)
    s = SimpleNamespace(task="lqr_fuel", n_tasks=7, n_ok=5, n_failed=2, seconds=3.25,
                        n_workers=2)
    assert sweep_cmd.verdict(s) == ("sweep with FAILED tasks: lqr_fuel, 7 tasks, 5 ok, 2 "
                                    "failed, 3.2 s on 2 workers")
    summ = {"points": 40, "failed": 0, "with_ratio": 30, "ratio_median": 1.8765,
            "ratio_min": 1.01, "ratio_max": 7.5, "fraction_within_10pct": 0.0333}
    assert atlas_cmd.verdict(summ) == ("IMSC spends a median 1.88x the certified minimum "
                                       "fuel (range 1.01 to 7.5) over 30 designs; 3.3 % "
                                       "within 10 % of the optimum")
    assert "no design" in atlas_cmd.verdict({"points": 3, "failed": 3})
    rep = {"case": "ch6", "html": "d/report.html", "failed": 1,
           "sections": [{"status": "ok"}, {"status": "failed"}]}
    assert report_cmd.verdict(rep) == ("report written with FAILED sections for ch6: 1 of 2 "
                                       "sections ok, 1 failed; open d/report.html")
    fit = SimpleNamespace(target=[1.0, 2.0], relative_residual=[0.01, -0.2], rms=0.1425)
    assert calibrate_cmd.verdict(fit) == ("the fitted blocks reproduce Table 6.1's 2 "
                                          "frequencies to 14.25 % RMS (largest residual "
                                          "20.0 %)")
    v = {"passed": False, "cases": ["ch6"], "counts": {"pass": 3, "fail": 1, "n/a": 0},
         "seconds": 1.0}
    assert verify_cmd.verdict(v).startswith("verification FAILED on ch6: 3 passed, 1 failed")


def test_every_command_has_quiet_and_the_hidden_no_progress_alias():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) >= {c.replace("_", "-") for c in COMMANDS}
    for name, p in sub.choices.items():
        acts = p._option_string_actions
        assert "--quiet" in acts, name
        assert acts["--no-progress"].dest == "quiet", name
        assert "--no-progress" not in p.format_help(), name   # deprecated: not advertised


def test_quiet_gives_no_stderr(capsys):
    """gap's stages go to stderr, --quiet (and the old --no-progress) silences them."""
    assert main(["gap", "--steps", "400", "--no-anatomy"]) == 0
    assert "solving the global problem" in capsys.readouterr().err
    for flag in ("--quiet", "--no-progress"):
        assert main(["gap", "--steps", "400", "--no-anatomy", flag]) == 0
        assert capsys.readouterr().err == ""


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.mark.parametrize("argv", [
    ["modes"],
    # about 300 kB of arcs: far more than a pipe holds, so the write meets the closed pipe
    ["minfuel", "--omega", "30", "--x0", "-5", "2", "--bound", "1", "--horizon", "300"],
])
def test_output_piped_into_head_ends_cleanly(argv):
    cmd = (f"{sys.executable} -m imsc_opt {' '.join(argv)} --quiet | head -1; "
           "echo \"status ${PIPESTATUS[0]}\" >&2")
    p = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=_env(),
                       cwd=ROOT, timeout=300)
    assert len(p.stdout.splitlines()) == 1
    assert "Traceback" not in p.stderr and "BrokenPipeError" not in p.stderr, p.stderr
    status = int(p.stderr.strip().splitlines()[-1].split()[-1])
    assert status in (0, BROKEN_PIPE)   # 0 when the output fit in the pipe before head quit


def test_a_closed_pipe_is_exit_141_without_traceback(monkeypatch):
    """Deterministic: stdout is a pipe whose reader is closed.  Written without the
    entry point's handler the write raises BrokenPipeError (the fault); through
    ``main`` the command ends with exit 141 and its stdout on devnull."""
    r, w = os.pipe()
    os.close(r)
    stream = os.fdopen(w, "w", buffering=1)
    try:
        with pytest.raises(BrokenPipeError):
            stream.write("x\n")
        monkeypatch.setattr(sys, "stdout", stream)
        assert main(["modes", "--quiet"]) == BROKEN_PIPE
        stream.write("after\n")   # stdout now points at devnull: no second error
        stream.flush()
    finally:
        monkeypatch.undo()
        stream.close()
