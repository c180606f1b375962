"""The public API as a notebook user meets it.

* every public call that takes a case accepts its name, a :class:`~imsc_opt.cases.Case`
  and the path of a case file (str or ``Path``), through one resolver
  (:func:`imsc_opt.cases.load_case`, :func:`imsc_opt.control_setup.as_setup`), and
  refuses anything else with a one-line :class:`~imsc_opt.errors.InputError` naming the
  input; the calls are found by signature, so a new one cannot be left out;
* the results have a short ``repr`` with units, ``to_dict()`` (plain data, JSON as it
  is) and ``to_frame()`` (:mod:`imsc_opt.results`).
"""

from __future__ import annotations

import doctest
import inspect
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import imsc_opt
from imsc_opt.case_file import packaged_case_path
from imsc_opt.cases import load_case
from imsc_opt.errors import InputError

CH6 = packaged_case_path("ch6")


def _quick(tmp_path: Path) -> Path:
    """Ch. VI as a case file that runs only the structure checks (a cheap campaign)."""
    p = tmp_path / "ch6_structure.toml"
    p.write_text(f'base = "{CH6.as_posix()}"\nname = "ch6s"\n[checks]\nrun = ["structure"]\n',
                 encoding="utf-8")
    return p


def _frequencies(r):
    return np.asarray(r.frequencies)


#: public call -> (call on a case form, the number that must agree between the forms);
#: each is run on the name, the Case and the path (str and Path) of the same case
FORMS = {
    "load_case": (lambda c: imsc_opt.load_case(c), lambda r: r.controlled_modes),
    "modal_analysis": (lambda c: imsc_opt.modal_analysis(c), _frequencies),
    "modal_plant": (lambda c: imsc_opt.modal_plant(c), lambda r: np.asarray(r.A)),
    "lqr_case": (lambda c: imsc_opt.lqr_case(c), lambda r: r.fuel),
    "design_case": (lambda c: imsc_opt.design_case(c), lambda r: r.fuel),
    "optimality_gap": (lambda c: imsc_opt.optimality_gap(
        c, steps=300, with_lqr=False, residual_modes=False, anatomy=False),
        lambda r: (r.J_imsc, r.J_global)),
    "fuel_versus_time": (lambda c: imsc_opt.fuel_versus_time(c, horizons=[5.0], steps=200),
                         lambda r: r["rows"][0]["J_global_lp"]),
    "gap_anatomy": (lambda c: imsc_opt.gap_anatomy(c, steps=300, method="dual",
                                                   allocation=False, minimum_time=False),
                    lambda r: (r.J_box, r.J_global)),
    "compare_solvers": (lambda c: imsc_opt.compare_solvers(c, steps=(200,),
                                                           solvers=("highs",), repeats=1),
                        lambda r: r["rows"][0]["objective"]),
    # a campaign on the structure checks only: the case's [checks] run (module-level
    # _quick) or the same selection on the Case
    "run_campaign": (lambda c: imsc_opt.run_campaign(c),
                     lambda r: [(k.name, k.status) for k in r.checks]),
    "plan_sensitivity": (lambda c: imsc_opt.plan_sensitivity(c, tables=False),
                         lambda r: (r.horizon, len(r.modes))),
    # on Dask workers: exercised by test_best_placement_takes_the_three_forms
    "best_placement": None,
}


def _takes_a_case(fn) -> bool:
    """A parameter named ``case`` or ``setup``, or annotated with a case type."""
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name in ("case", "setup") or
               any(t in str(p.annotation) for t in ("Case", "ControlSetup"))
               for p in params)


def test_every_public_call_taking_a_case_is_covered():
    found = {n for n in imsc_opt._API if not inspect.isclass(getattr(imsc_opt, n))
             and _takes_a_case(getattr(imsc_opt, n))}
    assert found == set(FORMS), (f"not covered here: {sorted(found - set(FORMS))}; "
                                 f"no longer public: {sorted(set(FORMS) - found)}")


def test_the_enumeration_sees_a_new_call():
    """The detector the coverage test relies on flags a call with a case parameter (by
    name or by annotation) and passes one without."""
    def by_name(case=None):
        return case

    def by_annotation(model: imsc_opt.Case):
        return model

    def neither(omega, rho=4.0):
        return omega

    assert _takes_a_case(by_name) and _takes_a_case(by_annotation)
    assert not _takes_a_case(neither)


def _forms(call, tmp_path):
    if call == "run_campaign":
        path = _quick(tmp_path)
        case = replace(load_case("ch6"), name="ch6s", check_groups=("structure",))
        return {"Case": case, "path": str(path), "Path": path}
    return {"name": "ch6", "Case": load_case("ch6"), "path": str(CH6), "Path": CH6}


@pytest.mark.parametrize("call", [c for c, v in FORMS.items() if v is not None])
def test_each_call_takes_a_name_a_case_and_a_path(call, tmp_path):
    run, key = FORMS[call]
    values = {form: key(run(spec)) for form, spec in _forms(call, tmp_path).items()}
    first = next(iter(values.values()))
    for form, v in values.items():
        assert np.array_equal(np.asarray(v, dtype=object), np.asarray(first, dtype=object)), \
            (call, form, v, first)


@pytest.mark.parametrize("call", sorted(FORMS))
@pytest.mark.parametrize("bad", [42, ["ch6"], "no-such-case", "missing.toml", ""])
def test_a_bad_case_is_a_one_line_error_naming_it(call, bad, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # "missing.toml" is missing here
    fn = getattr(imsc_opt, call)
    with pytest.raises(InputError) as exc:
        fn(bad)
    msg = str(exc.value)
    assert "\n" not in msg and "expected" in msg, msg
    assert msg.startswith(("CASE:", "missing.toml:")), msg


def test_run_campaign_by_name_resolves_as_the_other_forms(monkeypatch):
    """The name form of run_campaign (the full campaign is minutes: tested elsewhere)
    reaches the same Case object the resolver gives."""
    from imsc_opt import verify

    seen = []

    class Stop(Exception):
        pass

    class Spy:
        def __init__(self, case):
            seen.append(case)
            raise Stop

    monkeypatch.setattr(verify, "Context", Spy)
    with pytest.raises(Stop):
        imsc_opt.run_campaign("ch6")
    assert seen == [load_case("ch6")]


def test_modal_analysis_keeps_the_structure_form_and_reads_a_modal_case():
    from imsc_opt.modal import modal_analysis as eigensolver

    s = load_case("ch6").structure()
    assert np.array_equal(imsc_opt.modal_analysis(s).frequencies,
                          eigensolver(s, 12).frequencies)
    assert imsc_opt.modal_analysis(s, 4, method="dense").n_modes == 4
    beam = imsc_opt.modal_analysis("beam")
    assert beam.method == "modal file" and beam.n_modes == load_case("beam").n_modes
    with pytest.raises(InputError, match="options: expected none for modal case 'beam'"):
        imsc_opt.modal_analysis("beam", method="dense")


def test_best_placement_takes_the_three_forms(tmp_path):
    from distributed import Client

    path = tmp_path / "ch6c1.toml"
    path.write_text(f'base = "{CH6.as_posix()}"\nname = "ch6c1"\n[modes]\ncontrolled = 1\n'
                    '[actuators]\nset = "-2,-1,1"\n', encoding="utf-8")
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as client:
        a = imsc_opt.best_placement(str(path), "imsc", scheduler=client)
        b = imsc_opt.best_placement(path, "imsc", scheduler=client)
    assert (a.actuators, a.value) == (b.actuators, b.value)
    # a packaged Case as load_case returns it is its name (the objective is checked next)
    with pytest.raises(InputError, match="^objective:"):
        imsc_opt.best_placement(load_case("ch6"), "bogus")
    # any other Case cannot reach the workers: said in one line
    with pytest.raises(InputError, match="^case: expected a packaged case name or the path"):
        imsc_opt.best_placement(replace(load_case("ch6"), lqr_rho=2.0), "imsc")


# ------------------------------------------------------------------------ results
def test_results_have_a_short_repr_with_units_and_plain_dicts():
    g = imsc_opt.optimality_gap("ch6", steps=300, with_lqr=False, residual_modes=False,
                                anatomy=False)
    text = repr(g)
    assert text.startswith("GapResult(case='ch6', horizon=5 s, J_imsc=2.388 lbf s, ")
    assert "J_global=1.008 lbf s" in text and "anatomy=None" in text and len(text) < 200
    assert repr(g.global_optimum).startswith("GlobalOptimum(fuel=1.008 lbf s, lower=")
    d = g.to_dict()
    assert d["J_imsc"] == g.J_imsc and d["global_optimum"]["fuel"] == g.J_global
    assert isinstance(d["bounds"], list) and json.loads(json.dumps(d)) == d
    row = g.to_frame()
    assert row.shape[0] == 1 and row["J_global"].iloc[0] == g.J_global
    lqr = imsc_opt.modal_lqr([2.0, 3.0], rho=4)
    assert "omega=[2, 3] rad/s" in repr(lqr) and "array(" not in repr(lqr)
    f = lqr.to_frame()
    assert f.shape[0] == 2 and f["gain_velocity"].tolist() == lqr.gain_velocity.tolist()
    m = imsc_opt.modal_analysis("ch6")
    assert "frequencies=[2.078, 3.83, 4.922, ... (12)] rad/s" in repr(m)
    assert len(repr(m)) < 200 and "dof_map" not in m.to_dict()


def test_a_campaigns_frame_is_its_checks(tmp_path):
    r = imsc_opt.run_campaign(_quick(tmp_path))
    f = r.to_frame()
    assert f["name"].tolist() == [c.name for c in r.checks]
    assert f["status"].tolist() == [c.status for c in r.checks]
    assert f"checks=<{len(r.checks)} item" in repr(r), repr(r)
    c = r.counts()
    assert f"counts={{pass: {c['pass']}, fail: {c['fail']}, n/a: {c['n/a']}}}" in repr(r)
    assert "seconds=" in repr(r) and len(repr(r)) < 250


def test_the_repr_shows_arrays_short_and_survives_a_failing_property():
    from dataclasses import dataclass

    from imsc_opt.results import Result

    @dataclass(frozen=True, repr=False)
    class Planted(Result):
        _summary = (("x", "x", "s"), ("broken", "broken", ""))
        x: np.ndarray

        @property
        def broken(self):
            raise ZeroDivisionError

    text = repr(Planted(np.arange(1000.0)))
    assert text == "Planted(x=[0, 1, 2, ... (1000)] s, broken=<ZeroDivisionError>, ...)"
    assert Planted(np.arange(3.0)).to_dict() == {"x": [0.0, 1.0, 2.0]}


@pytest.mark.parametrize("module", ["imsc_opt.results", "imsc_opt.cases",
                                    "imsc_opt.control_setup", "imsc_opt"])
def test_the_docstring_examples_run(module):
    import importlib

    mod = importlib.import_module(module)
    with np.printoptions(sign="-", legacy=False):   # whatever an imported library set
        res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0, res
