"""``--plot DIR`` on gap, minfuel and place: the files are written and non-empty, every
axis that carries numbers is labelled with its unit, and a bad DIR is refused at once
(one line, exit 2)."""

from __future__ import annotations

import json
import os

import pytest

from imsc_opt.cli import main
from imsc_opt.report import figures as fg

try:
    from figure_units import unlabelled_axes
    from refusal import one_line_error
except ImportError:  # tests/ imported as a package
    from tests.figure_units import unlabelled_axes
    from tests.refusal import one_line_error

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0


@pytest.fixture
def checked_save(monkeypatch):
    """Record every figure :func:`imsc_opt.report.figures.save` writes with the axes
    that lack a unit."""
    seen = {}
    real = fg.save

    def save(fig, path):
        seen[os.path.basename(str(path))] = unlabelled_axes(fig)
        return real(fig, path)

    monkeypatch.setattr(fg, "save", save)
    return seen


def _written(paths):
    for p in paths:
        assert os.path.getsize(p) > 1000
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_the_unit_check_catches_a_bare_axis():
    fig, ax = fg.plt.subplots()
    ax.plot([0, 1], [0, 2])
    ax.set_xlabel("time (s)")
    assert len(unlabelled_axes(fig)) == 1          # y has numbers and no label
    ax.set_ylabel("force")
    assert len(unlabelled_axes(fig)) == 1          # a label without its unit
    ax.set_ylabel("force (lbf)")
    assert unlabelled_axes(fig) == []
    fg.plt.close(fig)


def test_gap_plot(tmp_path, capsys, checked_save):
    out = tmp_path / "figs"
    assert main(["gap", "--steps", "400", "--no-anatomy", "--plot", str(out), "--json",
                 "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    names = sorted(os.path.basename(p) for p in d["figures"])
    assert names == ["gap_forces.png", "gap_fuel_by_actuator.png", "gap_ladder.png"]
    _written(d["figures"])
    assert checked_save == dict.fromkeys(names, [])


def test_the_global_arcs_drawn_carry_the_certified_fuel():
    """The figure's per-actuator global fuels sum to the J_global the command prints."""
    from imsc_opt.gap import optimality_gap
    from imsc_opt.report.cli_figures import arcs_fuel

    g = optimality_gap("ch6", steps=400)
    total = sum(arcs_fuel(a) for a in g.global_optimum.arcs)
    assert total == pytest.approx(g.J_global, rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["minfuel", "--omega", "3", "--x0", "-0.5", "0.2", "--bound", "1", "--horizon", "4"],
    ["minfuel", "--omega", "0", "--x0", "-1", "1", "--bound", "1"],
    ["minfuel"],
])
def test_minfuel_plot(tmp_path, capsys, checked_save, argv):
    assert main([*argv, "--plot", str(tmp_path), "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    wrote = [ln.split(" ", 1)[1] for ln in lines if ln.startswith("wrote ")]
    assert sorted(os.path.basename(p) for p in wrote) == ["minfuel_plan.png",
                                                          "minfuel_state_plane.png"]
    _written(wrote)
    assert all(v == [] for v in checked_save.values()), checked_save


def test_place_figure(tmp_path, checked_save):
    """The lattice drawing of the best sets (the ranking's first ones)."""
    from imsc_opt.cases import load_case
    from imsc_opt.report.cli_figures import place_figures

    sets = [("-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1", "#1"),
            ("-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,2", "#2")]
    paths = place_figures(tmp_path, load_case("ch6"), sets, "best sets")
    _written(paths)
    assert checked_save == {"place_best_sets.png": []}


@pytest.mark.parametrize("cmd", [
    ["gap"], ["minfuel"], ["minfuel", "--omega", "3", "--x0", "0", "1", "--bound", "1"],
    ["place"],
])
def test_a_file_as_plot_dir_is_one_line_exit_2(tmp_path, capsys, cmd):
    f = tmp_path / "afile"
    f.write_text("x")
    one_line_error(capsys, [*cmd, "--plot", str(f)], "--plot", "this is a file")
    one_line_error(capsys, [*cmd, "--plot", str(tmp_path / "no" / "such")], "--plot")


def test_a_users_file_of_a_figures_name_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "gap_forces.png").write_text("mine")
    one_line_error(capsys, ["gap", "--plot", str(tmp_path)], "--plot", "gap_forces.png")
    assert (tmp_path / "gap_forces.png").read_text() == "mine"


@pytest.mark.permissions
@pytest.mark.skipif(ROOT_USER, reason="root ignores permissions")
def test_an_unwritable_plot_dir_is_one_line_exit_2(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        for cmd in (["gap"], ["minfuel"], ["place"]):
            one_line_error(capsys, [*cmd, "--plot", str(d)], "--plot", "writable")
    finally:
        d.chmod(0o700)
