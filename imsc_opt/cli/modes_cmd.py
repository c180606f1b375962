"""``imsc-opt modes``: natural frequencies, symmetry class and participation factors."""

from __future__ import annotations

import numpy as np

from imsc_opt.cases import load_case
from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.modal import impulse_state, modal_analysis

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"n_dof": "count", "n_modes": "count", "frequencies": "rad/s", "frequencies_hz": "Hz",
         "n_rigid": "count", "orthonormality_error": "-", "stiffness_error": "-",
         "shape_dofs": "count", "participation": "-", "modal_velocity": "modal velocity",
         "modal_displacement": "modal displacement", "amplitude": "modal displacement",
         "initial_condition.magnitude": "lbf s", "initial_condition.impulse_node": "count"}


def register(sub) -> None:
    p = sub.add_parser(
        "modes", help="lowest natural frequencies, symmetry and participation of a case",
        description="Solve K q = w^2 M q for the lowest modes (eqs. 2.62-2.65), classify them "
                    "symmetric/antisymmetric about the centre line (4.3, 4.4) and give the "
                    "mode participation factors for the case's initial condition (Fig. 6.3).",
        epilog="example: imsc-opt modes ch6 --n-modes 12 --json")
    p.add_argument("case", nargs="?", default=None,
                   help="packaged case (ch6, free) or a .npz/.mat/.mtx model; default ch6")
    p.add_argument("--n-modes", type=int, default=None, help="modes to compute (default 12)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def modes_report(case_spec: str | None = None, n_modes: int | None = None) -> dict:
    """The data ``imsc-opt modes`` prints, as a dict (the library call behind the CLI)."""
    from imsc_opt import budget
    from imsc_opt.modal import DENSE_LIMIT

    case = load_case(case_spec)
    if n_modes is not None and n_modes < 1:
        raise InputError("--n-modes", "a whole number >= 1", n_modes)
    if case.is_modal:
        return _modal_file_report(case, n_modes)
    if n_modes is not None and case.lattice is not None:  # sized before it is built
        N = budget.lattice_dof(case.lattice)
        dense = N <= DENSE_LIMIT or n_modes > N // 2  # modal_analysis's eigensolver choice
        budget.check_size("--n-modes", budget.modal_bytes(N, min(n_modes, N), dense),
                          f"{min(n_modes, N)} modes of {N:,} DOF"
                          + (" (dense eigh)" if dense else ""), n_modes)
    structure = case.structure()
    n = n_modes if n_modes is not None else case.computed_modes(structure.n_dof)
    N = structure.n_dof
    dense = N <= DENSE_LIMIT or n > N // 2
    budget.check_size("--n-modes", budget.modal_bytes(N, min(n, N), dense),
                      f"{min(n, N)} modes of {N:,} DOF" + (" (dense eigh)" if dense else ""), n)
    modal = modal_analysis(structure, n)
    out = {
        "case": case.name,
        "n_dof": structure.n_dof,
        "n_modes": modal.n_modes,
        "method": modal.method,
        "frequencies": modal.frequencies,
        "symmetry": list(modal.symmetry),
        "n_rigid": modal.n_rigid,
        "orthonormality_error": modal.orthonormality_error,
        "stiffness_error": modal.stiffness_error,
    }
    if case.impulse_node is not None and structure.dof_map is not None:
        st = impulse_state(modal, structure, case.impulse_node, case.impulse_dof,
                           case.impulse_magnitude)
        out["initial_condition"] = {"impulse_node": case.impulse_node,
                                    "dof_type": case.impulse_dof,
                                    "magnitude": case.impulse_magnitude}
        out["participation"] = st.participation
        out["modal_velocity"] = st.velocity
        out["amplitude"] = st.amplitude
    if case.target is not None:  # checked an equilibrium; the state is relative to it
        from dataclasses import replace

        from imsc_opt.control_setup import control_setup

        st = control_setup(replace(case, n_modes=modal.n_modes), structure=structure,
                           modal=modal, imsc=False).initial
        out["target"] = {"dofs": [list(d) for d in case.target[0]],
                         "displacement": list(case.target[1])}
        out["modal_displacement"] = st.displacement
        out["modal_velocity"] = st.velocity
    return out


def _modal_file_report(case, n_modes: int | None) -> dict:
    """``modes`` of a modal case: the modal file's frequencies (no eigenproblem: no M and
    K, so no symmetry class and no orthonormality measure) and the case's initial modal
    state (:func:`imsc_opt.control_setup.control_setup`)."""
    from dataclasses import replace

    from imsc_opt.control_setup import control_setup
    from imsc_opt.modal_data import load_modal_data, modal_model

    data = load_modal_data(case.modal_file)
    n = case.n_modes if n_modes is None else n_modes
    if n > data.n_modes:
        raise InputError("--n-modes", f"at most the {data.n_modes} modes of {data.source}", n)
    modal = modal_model(data, n)
    out = {"case": case.name, "n_dof": None, "n_modes": modal.n_modes,
           "method": f"modal file {case.modal_file}", "frequencies": modal.frequencies,
           "frequencies_hz": modal.frequencies / (2 * np.pi),
           "symmetry": list(modal.symmetry), "n_rigid": modal.n_rigid,
           "shape_dofs": int(data.grid_ids.size),
           "orthonormality_error": None, "stiffness_error": None}
    try:
        st = control_setup(replace(case, n_modes=n)).initial
    except InputError:  # e.g. no actuators at DOFs, or fewer modes than controlled
        return out
    out["modal_velocity"] = st.velocity
    out["modal_displacement"] = st.displacement
    return out


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt modes``, from the report's own numbers."""
    w = [float(x) for x in rep["frequencies"]]
    head = (f"case {rep['case']}: {rep['n_modes']} modes, {fmt(min(w), 6)} to "
            f"{fmt(max(w), 6)} rad/s, {rep['n_rigid']} rigid-body")
    if rep["orthonormality_error"] is None:
        return head + " (from a modal file: orthonormality not measured)"
    return head + f", orthonormal to {rep['orthonormality_error']:.1e} (|U^T M U - I|)"


def run(args) -> int:
    rep = modes_report(args.case, args.n_modes)
    if args.json:
        print_json(rep, kind="modes", units=UNITS)
        return 0
    print(verdict(rep))
    if rep["n_dof"] is None:  # a modal case
        print(f"case {rep['case']}: {rep['n_modes']} modes from the {rep['method']} (shapes "
              f"at {rep['shape_dofs']} DOFs, unit modal mass; no M and K: symmetry and "
              "orthonormality not measured)")
        v = rep.get("modal_velocity")
        rows = [[r + 1, fmt(float(w)), fmt(float(f)), fmt(float(v[r]), 4) if v is not None
                 else "-"] for r, (w, f) in enumerate(zip(rep["frequencies"],
                                                          rep["frequencies_hz"]))]
        print(format_table(["mode", "omega (rad/s)", "f (Hz)", "xi_dot(0) (modal/s)"], rows,
                           ">>>>"))
        return 0
    print(f"case {rep['case']}: {rep['n_dof']} DOF, {rep['n_modes']} modes ({rep['method']})")
    part = rep.get("participation")
    rows = []
    for r, (w, s) in enumerate(zip(rep["frequencies"], rep["symmetry"])):
        rows.append([r + 1, fmt(float(w)), s, fmt(float(part[r]), 4) if part is not None else "-"])
    print(format_table(["mode", "omega (rad/s)", "sym", "participation (-)"], rows, "><><"))
    print(f"orthonormality |U^T M U - I| = {rep['orthonormality_error']:.2e}, "
          f"|U^T K U - Lambda|/w_max^2 = {rep['stiffness_error']:.2e}")
    if rep.get("target") is not None:
        t = rep["target"]
        print(f"target (an equilibrium, K q = 0): {len(t['dofs'])} DOFs displaced; initial "
              "modal displacement relative to it: "
              + ", ".join(fmt(float(v), 6) for v in rep["modal_displacement"]))
    return 0
