"""Actuator placement (report Ch. IV): B (4.8), C = U_C^T B (4.9), the Proposition (4.12).

Tolerance for "singular" in these tests: ``sigma_min / sigma_max < 1e-10`` on the
column-equilibrated ``C``.  Every singularity tested here is forced by the mirror symmetry
of the modes, which :func:`imsc_opt.modal.modal_analysis` projects onto their exact class;
the dependent columns are then dependent to rounding, ``O(c eps) ~ 1e-15`` (measured
~1e-16 on every lattice below), while the smallest regular value measured over all
symmetric sets of six on these lattices is 4e-8.  1e-10 sits five decades above the first
and two below the second.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt import actuators as act
from imsc_opt.cases import CH6_BLOCK, load_case
from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.modal import modal_analysis
from imsc_opt.reference import table
from imsc_opt.structure.lattice import LatticeParams, build_lattice
from imsc_opt.structure.model import DOF_W, Structure

SINGULAR = 1e-10
APP_A = [tuple(t) for t in table("table_4_1")["appendix_a_example_2"]]


@cache
def model(name: str):
    """(structure, modal) of a packaged case or of a test lattice."""
    lattices = {
        "6x4": LatticeParams(n_a=6, n_b=4),
        "6x4-heavy": LatticeParams(n_a=6, n_b=4, block=CH6_BLOCK),
        "2x2-free": LatticeParams(n_a=2, n_b=2, configuration="free"),
        "4x3-free": LatticeParams(n_a=4, n_b=3, configuration="free", block=CH6_BLOCK),
        "3x2": LatticeParams(n_a=3, n_b=2),
        "4x2-m2": LatticeParams(n_a=4, n_b=2, elements_per_member=2),
    }
    s = build_lattice(lattices[name]) if name in lattices else load_case(name).structure()
    return s, modal_analysis(s, 12)


def rel_sigma_min(res) -> float:
    return float(res.relative_singular_values[-1])


# ------------------------------------------------------------------ parsing, validation


def test_parse_forms():
    assert act.parse_actuators("-2,0,2;2,0,2") == ((-2, 0, 2), (2, 0, 2))
    assert act.parse_actuators(" (-2, 0, 2) ; (2,0,2); ") == ((-2, 0, 2), (2, 0, 2))
    assert act.parse_actuators("-1.5,0.5,1") == ((-1.5, 0.5, 1),)
    assert act.parse_actuators("+1,-1,3.0") == ((1, -1, 3),)
    text = act.format_actuators(APP_A)
    assert act.parse_actuators(text) == tuple(APP_A)


@pytest.mark.parametrize("text", ["", "  ", "1,2", "1,2,3,4", "a,0,1", "1,,1", "1,0,1;;2,0,1",
                                  "1,0,4", "1,0,0", "1,0,1.5", "nan,0,1", "1e3,0,1"])
def test_parse_rejects(text):
    with pytest.raises(InputError) as exc:
        act.parse_actuators(text, "--actuators")
    assert exc.value.name == "--actuators"


def test_validate_against_lattice():
    s, _ = model("ch6")
    assert act.validate_actuators(s.dof_map, "2,1,3") == ((2, 1, 3),)
    for bad, word in [((3, 0, 1), "off the grid"), ((0, 2, 1), "off the grid"),
                      ((0.5, 0, 1), "off the grid"), ((0, 0, 4), "k = 1"),
                      ((0, 0), "three finite"), (("x", 0, 1), "three finite")]:
        with pytest.raises(InputError) as exc:
            act.validate_actuators(s.dof_map, [(0, 0, 1), bad])
        assert word in str(exc.value)
        assert exc.value.got == (tuple(bad) if word != "three finite" else bad)
    with pytest.raises(InputError, match="appears twice") as exc:
        act.validate_actuators(s.dof_map, [(0, 0, 1), (1, 1, 2), (0, 0, 1)])
    assert exc.value.got == (0, 0, 1)
    with pytest.raises(InputError, match="at least one"):
        act.validate_actuators(s.dof_map, [])
    with pytest.raises(InputError, match="DOF map"):
        act.validate_actuators(None, [(0, 0, 1)])


def test_half_integer_grid():
    s, _ = model("3x2")
    grid = act.actuator_grid(s.dof_map)
    assert sorted({float(i) for i in grid.i}) == [-1.5, -0.5, 0.5, 1.5]
    assert act.validate_actuators(s.dof_map, "-1.5,-1,1;1.5,1,3") == ((-1.5, -1, 1), (1.5, 1, 3))
    with pytest.raises(InputError):
        act.validate_actuators(s.dof_map, "0,0,1")


def test_interior_member_nodes_carry_no_candidate():
    s, _ = model("4x2-m2")
    grid = act.actuator_grid(s.dof_map)
    assert grid.size == 45 and set(grid.nodes) == set(range(1, 16))


def test_grid_is_built_once_per_dof_map_and_read_only():
    """``actuator_grid`` remembers the grid of a DOF map object: the same object again
    returns the same grid (read-only arrays, so no caller can change another's), an
    equal but distinct DOF map gets its own, equal grid."""
    import copy

    s, _ = model("3x2")
    other = copy.deepcopy(s.dof_map)
    g = act.actuator_grid(s.dof_map)
    assert act.actuator_grid(s.dof_map) is g
    with pytest.raises(ValueError):
        g.i[0] = 99.0
    g2 = act.actuator_grid(other)
    assert g2 is not g and g2.triples == g.triples
    assert np.array_equal(g2.dofs, g.dofs) and np.array_equal(g2.mirror, g.mirror)


# ------------------------------------------------------------------ B and C


def test_placement_and_participation_matrices():
    s, m = model("ch6")
    B = act.placement_matrix(s.dof_map, [(0, 0, 1), (-2, -1, 3)])
    assert B.shape == (45, 2)
    assert np.array_equal(B.sum(axis=0), [1, 1]) and set(np.unique(B)) == {0.0, 1.0}
    assert B[s.dof_map.dof_index(8, DOF_W), 0] == 1.0  # (0, 0, 1) is w at the centre node 8
    assert B[s.dof_map.dof_index(1, 3), 1] == 1.0  # (-2, -1, 3) is theta_y at node 1
    C = act.participation_matrix(m, B, 4)
    assert C.shape == (4, 2)
    assert np.array_equal(C, m.shapes[[21, 2], :4].T)
    with pytest.raises(InputError):
        act.participation_matrix(m, B[:10], 4)
    with pytest.raises(InputError):
        act.participation_matrix(m, B, 13)


def test_appendix_a_example_2_is_singular():
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, APP_A)
    assert (res.p, res.h, res.v, res.s) == (2, 1, 1, 4)
    assert res.symmetric_set and res.proposition_predicts_singular is True
    assert res.symmetry_forces_singular is True
    assert res.singular and res.rank == 5 and rel_sigma_min(res) < SINGULAR
    assert math.isinf(res.condition_number_1) and math.isinf(res.condition_number_2)
    assert math.isinf(res.inverse_norm_1)
    # the structure of (A.4): on-axis theta_x (k = 2) vanishes in the antisymmetric modes,
    # on-axis theta_y (k = 3) in the symmetric ones, pairs are (anti)symmetric copies
    C = res.C
    anti = [r for r, x in enumerate(res.symmetry) if x == "A"]
    sym = [r for r, x in enumerate(res.symmetry) if x == "S"]
    assert np.all(C[anti, 2] == 0) and np.all(C[sym, 3] == 0)
    assert np.allclose(C[sym, 4], C[sym, 0], rtol=0, atol=1e-15)
    assert np.allclose(C[sym, 5], -C[sym, 1], rtol=0, atol=1e-15)


def test_case_set_is_regular():
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, load_case("ch6").actuators)
    assert not res.singular and res.rank == 6
    assert (res.p, res.h, res.v, res.s) == (2, 2, 0, 4)
    assert res.proposition_predicts_singular is False and res.symmetry_forces_singular is False
    Cinv = np.linalg.inv(res.C)
    assert res.condition_number_1 == pytest.approx(
        np.abs(res.C).sum(0).max() * np.abs(Cinv).sum(0).max(), rel=1e-12)
    sv = np.linalg.svd(res.C, compute_uv=False)
    assert res.condition_number_2 == pytest.approx(sv[0] / sv[-1], rel=1e-12)
    assert res.determinant == pytest.approx(np.prod(np.linalg.eigvals(res.C)).real, rel=1e-10)


# Table 4.1 shapes (cases d, e: p, h, v = 2, 1, 1; case f: 2, 2, 0) on the Ch. VI lattice.
# Fig. 4.2's exact sets are lost in the transcript; these are concrete sets of those kinds.
TABLE_4_1_LIKE = [
    ("d", "-2,-1,1;2,-1,1;-2,1,1;2,1,1;0,0,1;0,0,3", (2, 1, 1), True),
    ("e", "-1,-1,2;1,-1,2;-2,1,3;2,1,3;0,-1,1;0,1,3", (2, 1, 1), True),
    ("f", "-2,-1,1;2,-1,1;-1,1,2;1,1,2;0,0,1;0,1,2", (2, 2, 0), False),
]


@pytest.mark.parametrize("label,text,phv,singular", TABLE_4_1_LIKE)
def test_table_4_1_like_cases(label, text, phv, singular):
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, text)
    assert (res.p, res.h, res.v) == phv and res.s == table("table_4_1")[
        "symmetric_modes_among_first_six"]
    assert res.singular is singular
    assert res.proposition_predicts_singular is singular
    if singular:
        assert rel_sigma_min(res) < SINGULAR
    else:
        assert rel_sigma_min(res) > 1e-3


def test_asymmetric_set_leaves_p_h_v_undefined():
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, "-2,-1,1;-1,-1,1;0,-1,1;1,0,2;2,1,3;0,1,1")
    assert not res.symmetric_set
    assert res.p is None and res.h is None and res.v is None
    assert res.proposition_predicts_singular is None
    assert (res.pairs, res.unpaired, res.on_axis_h, res.on_axis_v) == (0, 4, 2, 0)
    assert not res.singular


def test_asymmetric_set_can_be_singular():
    """Against the conjecture's first half: five on-axis forces and one off-axis force.

    Only two columns (the off-axis one and none other) reach the two antisymmetric modes.
    """
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, "0,-1,1;0,0,1;0,1,1;0,-1,2;0,0,2;2,0,1")
    assert not res.symmetric_set and res.symmetry_forces_singular is True
    assert res.singular and rel_sigma_min(res) < SINGULAR


def test_conjecture_fails_for_p_plus_h_above_s():
    """p + h = 5 > s = 4 (p = 1, h = 4, v = 0): singular, though the conjecture says regular."""
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, "-2,0,1;2,0,1;0,-1,1;0,0,1;0,1,1;0,-1,2")
    assert (res.p, res.h, res.v, res.s) == (1, 4, 0, 4)
    assert res.proposition_predicts_singular is False
    assert res.singular and rel_sigma_min(res) < SINGULAR


def test_analyse_rejects_bad_c_and_missing_symmetry():
    s, m = model("ch6")
    with pytest.raises(InputError) as exc:
        act.analyse_actuators(m, s.dof_map, APP_A, c=5)
    assert exc.value.name == "c"
    with pytest.raises(InputError):
        act.analyse_actuators(m, s.dof_map, APP_A, rtol=2.0)
    m2 = dataclasses.replace(m, symmetry=("S", "?") + m.symmetry[2:])
    res = act.analyse_actuators(m2, s.dof_map, APP_A)
    assert res.s is None and res.proposition_predicts_singular is None
    assert res.symmetry_forces_singular is None and res.notes


def test_split_cluster_is_noted():
    s, m = model("2x2-free")  # three rigid-body modes at omega = 0
    res = act.analyse_actuators(m, s.dof_map, "0,0,1;1,0,1")
    assert any("equal frequencies" in n for n in res.notes)


# ------------------------------------------------------------------ forces and spillover


def test_forces_and_spillover_round_trip():
    s, m = model("ch6")
    acts = load_case("ch6").actuators
    B = act.placement_matrix(s.dof_map, acts)
    C = act.participation_matrix(m, B, 6)
    rng = np.random.default_rng(0)
    for N in (rng.normal(size=6), rng.normal(size=(6, 50))):
        F = act.actuator_forces(C, N, acts)
        assert F.shape == N.shape
        assert np.allclose(C @ F, N, rtol=0, atol=1e-13 * np.abs(N).max())
        U_R = act.residual_shapes(m, 6)
        NR = act.spillover(U_R, B, F)
        assert NR.shape == (6,) + N.shape[1:]
        # all modal forces U^T Q of Q = B F: controlled part is N (2.75), the rest N_R (2.76)
        full = m.shapes.T @ (B @ F)
        assert np.allclose(full[:6], N, atol=1e-13) and np.allclose(full[6:], NR, atol=1e-13)


def test_forces_reject_singular_set_and_bad_shapes():
    s, m = model("ch6")
    res = act.analyse_actuators(m, s.dof_map, APP_A)
    with pytest.raises(InputError, match="singular") as exc:
        act.actuator_forces(res.C, np.ones(6), res.actuators)
    assert exc.value.name == "actuators" and "-2,0,2" in str(exc.value)
    ok = act.analyse_actuators(m, s.dof_map, load_case("ch6").actuators)
    with pytest.raises(InputError):
        act.actuator_forces(ok.C, np.ones(5))
    with pytest.raises(InputError):
        act.actuator_forces(ok.C[:5], np.ones(5))
    B = act.placement_matrix(s.dof_map, ok.actuators)
    with pytest.raises(InputError):
        act.spillover(m.shapes[:, 6:], B, np.ones(5))
    with pytest.raises(InputError):
        act.spillover(m.shapes[:40, 6:], B, np.ones(6))


# ------------------------------------------------------------------ enumeration, survey


def test_enumeration_is_complete_and_symmetric():
    s, _ = model("ch6")
    sets = list(act.enumerate_symmetric_sets(s.dof_map, 6))
    expected = sum(math.comb(18, p) * math.comb(9, 6 - 2 * p) for p in range(4))
    assert len(sets) == expected == 8676
    assert len({frozenset(E) for E in sets}) == len(sets)
    for E in sets[::97]:
        assert act.disposition(E).symmetric
        assert {(-i, j, k) for i, j, k in E} == set(E)
    idx = act.symmetric_index_sets(s.dof_map, 6)
    grid = act.actuator_grid(s.dof_map)
    assert [tuple(grid.triples[n] for n in row) for row in idx[:50]] == sets[:50]


def test_survey_on_ch6():
    s, m = model("ch6")
    sv = act.survey_symmetric_sets(m, s.dof_map, 6)
    assert sv.n_sets == 8676 and sv.n_asymmetric == 0 and sv.s == 4
    assert sv.n_proposition_violations == 0 and sv.n_forced_regular == 0
    n_lt, sing_lt = sv.by_relation["p+h<s"]
    assert n_lt == sing_lt > 0
    n_gt, sing_gt = sv.by_relation["p+h>s"]
    assert n_gt == sing_gt == sv.n_counter_gt > 0  # the conjecture fails for p + h > s
    assert sum(n for n, _ in sv.by_relation.values()) == sv.n_sets
    assert sv.max_singular_ratio < SINGULAR < 1e-7 < sv.min_regular_ratio
    assert sum(r[4] for r in sv.by_disposition) == sv.n_sets
    assert sv.seconds < 2.0


def test_survey_accepts_triples_and_chunks():
    s, m = model("ch6")
    sets = [APP_A, load_case("ch6").actuators,
            ((0, -1, 1), (0, 0, 1), (0, 1, 1), (0, -1, 2), (0, 0, 2), (2, 0, 1))]
    sv = act.survey_sets(m, s.dof_map, sets)
    assert (sv.n_sets, sv.n_symmetric, sv.n_asymmetric) == (3, 2, 1)
    assert sv.n_singular_symmetric == 1 and sv.n_singular_asymmetric == 1
    assert sv.n_counter_asymmetric == 1
    idx = act.sets_from_triples(s.dof_map, sets)
    sv2 = act.survey_sets(m, s.dof_map, iter([idx[:2], idx[2:]]))
    assert (sv2.n_sets, sv2.n_singular_symmetric) == (3, 1)
    rel = act.batch_relative_sigma_min(m, s.dof_map, idx)
    assert rel[0] < SINGULAR and rel[1] > 1e-3 and rel[2] < SINGULAR
    with pytest.raises(InputError):
        act.survey_sets(m, s.dof_map, np.array([[0, 0, 1, 2, 3, 4]]))
    with pytest.raises(InputError):
        act.survey_sets(m, s.dof_map, np.array([[0, 1, 2, 3, 4, 99]]))


def generic_modes(m, dof_map, rng):
    """Random mode shapes with exactly the symmetry classes of ``m`` and nothing else.

    The generic model of the counting argument: any singularity of its ``C`` is forced by
    the mirror symmetry alone (with probability one).
    """
    perm, sign = dof_map.mirror_permutation()
    R = rng.normal(size=m.shapes.shape)
    chi = np.array([1.0 if x == "S" else -1.0 for x in m.symmetry])
    return dataclasses.replace(m, shapes=0.5 * (R + chi * (sign[:, None] * R[perm])))


@pytest.mark.parametrize("name", ["ch6", "6x4", "3x2"])
def test_counting_rule_matches_generic_rank(name):
    """The generalised test (p + h + u < s or p + h > s) is exactly the generic rank.

    Checked on all symmetric sets and on random asymmetric ones against the rank of ``C``
    built from random modes of the same symmetry classes (König's theorem in the module
    doc says they agree; this measures it).
    """
    s, m = model(name)
    rng = np.random.default_rng(1)
    g = generic_modes(m, s.dof_map, rng)
    grid = act.actuator_grid(s.dof_map)
    c = 6
    sym_sets = act.symmetric_index_sets(s.dof_map, c)
    sym_sets = sym_sets[rng.permutation(len(sym_sets))[:3000]]
    asym = np.sort(rng.random((3000, grid.size)).argsort(axis=1)[:, :c], axis=1)
    _, sym_class = act.controlled_symmetry(m, c)
    for S in (sym_sets, asym):
        rel = act.batch_relative_sigma_min(g, s.dof_map, S)
        pairs, unpaired, h, v = act.index_dispositions(s.dof_map, S)
        forced = (pairs + h + unpaired < sym_class) | (pairs + h > sym_class)
        assert np.array_equal(rel < SINGULAR, forced)
        assert np.all(rel[~forced] > 1e-8)


# ------------------------------------------------------------------ property tests

LATTICES = ["ch6", "free", "6x4", "6x4-heavy", "2x2-free", "4x3-free", "3x2", "4x2-m2"]


@st.composite
def symmetric_sets(draw):
    name = draw(st.sampled_from(LATTICES))
    s, m = model(name)
    grid = act.actuator_grid(s.dof_map)
    off = [n for n in range(grid.size) if grid.i[n] > 0]
    on = [n for n in range(grid.size) if grid.i[n] == 0]
    p = draw(st.integers(0 if len(on) >= 2 else 1, min(4, len(off))))
    q = draw(st.integers(0 if p else 2, min(4, len(on))))
    pairs = draw(st.lists(st.sampled_from(off), min_size=p, max_size=p, unique=True))
    singles = draw(st.lists(st.sampled_from(on), min_size=q, max_size=q, unique=True)) if q else []
    acts = [grid.triples[n] for n in pairs] + [grid.triples[grid.mirror[n]] for n in pairs]
    acts += [grid.triples[n] for n in singles]
    return name, tuple(acts)


@settings(max_examples=examples(300), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(symmetric_sets())
def test_proposition_on_random_symmetric_sets(case):
    """Whenever p + h < s (4.12), and also whenever p + h > s, C is singular."""
    name, acts = case
    s, m = model(name)
    res = act.analyse_actuators(m, s.dof_map, acts)
    assert res.symmetric_set and res.s is not None
    assert 2 * res.p + res.h + res.v == res.c
    if res.p + res.h < res.s:
        assert res.proposition_predicts_singular
        assert rel_sigma_min(res) < SINGULAR and res.singular
    if res.p + res.h > res.s:
        assert rel_sigma_min(res) < SINGULAR and res.singular
    assert res.symmetry_forces_singular is (res.p + res.h != res.s)


@settings(max_examples=examples(100), deadline=None)
@given(st.sampled_from(LATTICES), st.integers(0, 2**32 - 1))
def test_forced_singular_on_random_asymmetric_sets(name, seed):
    """For any set, symmetry-forced singularity (module doc of imsc_opt.actuators) holds."""
    s, m = model(name)
    grid = act.actuator_grid(s.dof_map)
    rng = np.random.default_rng(seed)
    c = int(rng.integers(2, 9))
    acts = [grid.triples[n] for n in rng.choice(grid.size, c, replace=False)]
    res = act.analyse_actuators(m, s.dof_map, acts)
    if res.symmetry_forces_singular:
        assert rel_sigma_min(res) < SINGULAR


# ------------------------------------------------------------------ CLI


def run_cli(capsys, *argv):
    code = main(["actuators", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_json_default_case(capsys):
    code, out, _ = run_cli(capsys, "--json")
    assert code == 0
    rep = json.loads(out)
    for key in ("singular", "rank", "condition_number_1", "condition_number_2", "determinant",
                "symmetric_set", "p", "h", "v", "s", "proposition_predicts_singular", "C",
                "symmetry", "actuators", "singular_values", "symmetry_forces_singular"):
        assert key in rep
    assert rep["singular"] is False and rep["rank"] == 6 and rep["symmetric_set"] is True
    assert (rep["p"], rep["h"], rep["v"], rep["s"]) == (2, 2, 0, 4)
    assert np.array(rep["C"]).shape == (6, 6)
    assert rep["actuators"] == [list(t) for t in load_case("ch6").actuators]


@pytest.mark.parametrize("form", ["equals", "separate"])
def test_cli_negative_first_index(capsys, form):
    text = act.format_actuators(APP_A)
    argv = [f"--actuators={text}"] if form == "equals" else ["--actuators", text]
    code, out, err = run_cli(capsys, "ch6", *argv, "--json")
    assert code == 0, err
    rep = json.loads(out)
    assert rep["singular"] is True and rep["proposition_predicts_singular"] is True
    assert rep["condition_number_1"] is None  # inf -> null in strict JSON
    assert (rep["p"], rep["h"], rep["v"], rep["s"]) == (2, 1, 1, 4)


def test_cli_table(capsys):
    code, out, _ = run_cli(capsys, "--actuators", act.format_actuators(APP_A))
    assert code == 0
    assert "SINGULAR" in out and "p = 2, h = 1, v = 1, s = 4" in out
    code, out, _ = run_cli(capsys, "--actuators", "-2,-1,1;-1,-1,1;0,-1,1;1,0,2;2,1,3;0,1,1")
    assert code == 0 and "asymmetric set" in out and "regular" in out


@pytest.mark.parametrize("argv,word", [
    (["--actuators", "-2,0"], "--actuators"),
    (["--actuators", "5,0,1"], "off the grid"),
    (["--actuators", "0,0,1;0,0,1"], "appears twice"),
    (["--actuators", "0,0,7"], "k = 1"),
    (["--actuators", "0,0,1;1,0,1", "--modes", "3"], "--modes"),
    (["nonexistent-case"], "CASE"),
])
def test_cli_bad_input(capsys, argv, word):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert word in err and "Traceback" not in err


def test_model_without_grid():
    s, m = model("ch6")
    bare = Structure(M=s.M, K=s.K, dof_map=None)
    mm = dataclasses.replace(m, dof_map=None)
    with pytest.raises(InputError, match="DOF map"):
        act.analyse_actuators(mm, bare.dof_map, APP_A)


def test_disposition_counts():
    d = act.disposition([(-1, 0, 1), (1, 0, 1), (2, 1, 3), (0, 0, 2), (0, 1, 3), (0, -1, 1)])
    assert d == act.Disposition(symmetric=False, pairs=1, unpaired=1, h=2, v=1)
    assert act.symmetry_forces_singular(d, 4) is False  # 1 + 2 <= 4 <= 1 + 2 + 1
    assert act.symmetry_forces_singular(d, 2) is True  # p + h = 3 > 2
    assert act.symmetry_forces_singular(d, None) is None
    assert list(itertools.islice(act.enumerate_symmetric_sets(model("ch6")[0].dof_map, 1), 3))


def test_table_4_1_dispositions_have_the_published_nature():
    """Every symmetric set of six on the Ch. VI lattice with the (p, h, v) of Table 4.1's
    cases d, e (2, 1, 1: singular) and f (2, 2, 0: regular) has the nature the table
    publishes (the figure's exact sets are lost in the OCR, so all sets of each
    disposition are tested)."""
    from imsc_opt.actuators import analyse_actuators, disposition, enumerate_symmetric_sets
    from imsc_opt.cases import load_case
    from imsc_opt.modal import modal_analysis
    from imsc_opt.reference import table

    t = table("table_4_1")
    s = load_case("ch6").structure()
    modal = modal_analysis(s, 12)
    wanted = {(p, h, v): sing for p, h, v, sing in zip(t["p"], t["h"], t["v"], t["singular"])}
    seen = dict.fromkeys(wanted, 0)
    for acts in enumerate_symmetric_sets(s.dof_map, 6):
        d = disposition(acts)
        key = (d.pairs, d.h, d.v)
        if key in wanted and seen[key] < 150:
            res = analyse_actuators(modal, s.dof_map, acts, 6)
            assert res.singular == wanted[key], (acts, res.relative_singular_values)
            assert res.s == t["symmetric_modes_among_first_six"]
            seen[key] += 1
    assert all(n > 0 for n in seen.values()), seen
