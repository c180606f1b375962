"""Files: output paths validated before any work, no file the command did not write is
ever replaced or deleted, and input-file problems are one line (exit 2), never a traceback."""

from __future__ import annotations

import json
import os

import pytest
from refusal import one_line_error

from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.report.render import (
    MANIFEST,
    SECTIONS,
    build_report,
    check_report_dir,
    previous_outputs,
    write_report,
)

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0  # root ignores permissions


def permissions(reason):
    """Mark a test that needs file permissions enforced: skipped as root (``reason``),
    run by ``.ci/permission_tests`` (``pytest -m permissions``) as an unprivileged user."""
    def mark(test):
        return pytest.mark.permissions(pytest.mark.skipif(ROOT_USER, reason=reason)(test))
    return mark


# --------------------------------------------------------------------------- output paths

@pytest.fixture
def paths(tmp_path):
    (tmp_path / "afile").write_text("x")
    return tmp_path


@pytest.mark.parametrize("argv,needle", [
    (["report", "--out", ""], "--out: expected a folder name"),
    (["report", "--out", "{t}/missing/sub"], "does not exist"),
    (["report", "--out", "{t}/afile"], "expected a folder (this is a file)"),
    (["report", "--out", "{t}/afile/sub"], "is a file, not a folder"),
    (["lqr", "--plot", ""], "--plot: expected a folder name"),
    (["lqr", "--plot", "{t}/missing/sub"], "does not exist"),
    (["lqr", "--plot", "{t}/afile"], "expected a folder (this is a file)"),
    (["lqr", "--omega", "1", "--plot", "{t}"], "--plot"),
    (["sweep", "lqr_fuel", "--out", ""], "--out: expected a file name"),
    (["sweep", "lqr_fuel", "--out", "{t}"], "ending in .csv or .parquet"),
    (["sweep", "lqr_fuel", "--out", "{t}/missing/x.csv"], "does not exist"),
    (["sweep", "lqr_fuel", "--out", "{t}/afile/x.csv"], "is a file, not a folder"),
    (["compare-solvers", "--plot", ""], "--plot: expected a file name"),
    (["compare-solvers", "--plot", "{t}/x.txt"], "ending in .png"),
    (["compare-solvers", "--plot", "{t}/missing/x.png"], "does not exist"),
])
def test_bad_output_paths_refused_before_work(paths, capsys, argv, needle):
    argv = [a.replace("{t}", str(paths)) for a in argv]
    one_line_error(capsys, argv, needle)


@permissions("root writes into read-only folders")
def test_read_only_folder_refused(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        one_line_error(capsys, ["report", "--out", str(ro)], "writable")
        one_line_error(capsys, ["sweep", "lqr_fuel", "--out", str(ro / "x.csv")], "writable")
        one_line_error(capsys, ["lqr", "--plot", str(ro / "sub")], "writable")
    finally:
        ro.chmod(0o755)


# --------------------------------------------------------------------------- report --out

def _one_section_report():
    return build_report("ch6", sections=[SECTIONS[0], SECTIONS[1]])


def test_report_never_touches_a_users_files(tmp_path, capsys):
    user_fig = tmp_path / "fig01-mine.png"
    user_fig.write_bytes(b"\x89PNG user data")
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    one_line_error(capsys, ["report", "--out", str(tmp_path)], "fig01-mine.png")
    with pytest.raises(InputError, match="fig01-mine.png"):
        write_report(_one_section_report(), tmp_path)
    assert user_fig.read_bytes() == b"\x89PNG user data" and notes.read_text() == "mine"
    user_fig.unlink()
    (tmp_path / "report.md").write_text("my own notes")  # a user's file of the same name
    with pytest.raises(InputError, match="report.md"):
        check_report_dir(tmp_path)
    assert (tmp_path / "report.md").read_text() == "my own notes"


def test_report_replaces_only_its_own_files(tmp_path):
    (tmp_path / "keep.png").write_bytes(b"user")
    (tmp_path / "notes.txt").write_text("mine")
    rep = _one_section_report()
    paths = write_report(rep, tmp_path)
    names = {p.name for p in paths["figures"]}
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert set(manifest["files"]) == names | {"report.html", "report.md"}
    assert previous_outputs(tmp_path) == set(manifest["files"])
    # a stale figure of our own earlier report is removed, a user's files never
    stale = tmp_path / "fig09-old.png"
    stale.write_bytes(b"ours")
    manifest["files"].append(stale.name)
    (tmp_path / MANIFEST).write_text(json.dumps(manifest))
    write_report(rep, tmp_path)
    assert not stale.exists()
    assert (tmp_path / "keep.png").read_bytes() == b"user"
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert {p.name for p in tmp_path.glob("fig*.png")} == names


def test_report_written_before_manifests_is_recognised(tmp_path):
    """A folder of an earlier report without a manifest (e.g. a committed reports/ch6):
    its report.md and the figures it links are ours, nothing else."""
    rep = _one_section_report()
    write_report(rep, tmp_path)
    (tmp_path / MANIFEST).unlink()
    linked = {p.name for p in tmp_path.glob("fig*.png")}
    assert previous_outputs(tmp_path) == linked | {"report.md", "report.html"}
    (tmp_path / "fig07-user.png").write_bytes(b"user")
    with pytest.raises(InputError, match="fig07-user.png"):
        check_report_dir(tmp_path)
    (tmp_path / "fig07-user.png").unlink()
    write_report(rep, tmp_path)  # replaces its own files
    assert (tmp_path / MANIFEST).is_file()


def test_lqr_plot_never_overwrites_a_users_file(tmp_path, capsys):
    (tmp_path / "fig6_8_fuel.png").write_bytes(b"user")
    one_line_error(capsys, ["lqr", "--plot", str(tmp_path)], "fig6_8_fuel.png")
    assert (tmp_path / "fig6_8_fuel.png").read_bytes() == b"user"


def test_lqr_plot_rewrites_its_own_figures(tmp_path):
    from imsc_opt.report.lqr_figures import FIGURE_NAMES

    out = tmp_path / "figs"
    assert main(["lqr", "ch6", "--plot", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURE_NAMES)
    assert main(["lqr", "ch6", "--plot", str(out)]) == 0  # its own files: replaced


# --------------------------------------------------------------------------- input files

def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return str(p)


@pytest.mark.parametrize("name,data,needle", [
    ("latin1.toml", b'name = "caf\xe9"\n', "expected a UTF-8 TOML text file"),
    ("bad.toml", "name = \n", "expected valid TOML"),
    ("basedir.toml", 'base = "."\nname = "x"\n', "key 'base'"),
    ("basenpz.toml", 'base = "m.npz"\nname = "x"\n', "key 'base'"),
    ("basemissing.toml", 'base = "nope.toml"\nname = "x"\n', "existing case file"),
    ("baseempty.toml", 'base = ""\nname = "x"\n', "key 'base'"),
    ("corrupt.mat", b"\x00\x01garbage", "readable MATLAB .mat file"),
    ("short.mat", b"MATLAB", "readable MATLAB .mat file"),
    ("corrupt.npz", b"PK\x03\x04garbage", "readable .npz archive"),
    ("bad_M.mtx", b"\xff\xfe garbage", "readable MatrixMarket"),
])
def test_bad_input_files_are_one_line(tmp_path, capsys, name, data, needle):
    if name == "bad_M.mtx":
        _write(tmp_path, "bad_K.mtx", data)
    one_line_error(capsys, ["modes", _write(tmp_path, name, data)], name, needle)


def test_truncated_mat_file(tmp_path, capsys):
    import numpy as np
    import scipy.io as sio

    p = tmp_path / "full.mat"
    sio.savemat(p, {"M": np.eye(30), "K": np.eye(30)})
    half = _write(tmp_path, "half.mat", p.read_bytes()[: p.stat().st_size // 2])
    one_line_error(capsys, ["modes", half], "half.mat", "readable MATLAB .mat file")


def test_folder_and_missing_case_files(tmp_path, capsys):
    (tmp_path / "dir.toml").mkdir()
    one_line_error(capsys, ["modes", str(tmp_path / "dir.toml")], "a directory")
    one_line_error(capsys, ["modes", str(tmp_path / "no.toml")], "no.toml", "no such file")
    (tmp_path / "dir.npz").mkdir()
    one_line_error(capsys, ["modes", str(tmp_path / "dir.npz")], "dir.npz")


@permissions("root reads unreadable files")
def test_unreadable_files(tmp_path, capsys):
    for name in ("case.toml", "m.npz"):
        p = tmp_path / name
        p.write_text('name = "x"\n')
        p.chmod(0)
        try:
            one_line_error(capsys, ["modes", str(p)], name)
        finally:
            p.chmod(0o644)
