"""The report section ``case``: The case and the model.
"""

from __future__ import annotations

import re
from pathlib import Path

from imsc_opt.report.document import ReportContext, Section, Table, num, section

_UNITS = {"member_length": "in", "width": "in", "thickness": "in", "E": "psi",
          "density": "lb/in^3", "size": "in", "mass": "lbf s^2/in", "inertia_x": "lbf s^2 in",
          "inertia_y": "lbf s^2 in", "length": "in", "diameter": "in", "pretension": "lbf",
          "gravity": "in/s^2"}


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def case_file_notes(path: Path) -> list[tuple[str, str]]:
    """The comments of a TOML case file as ``(table it belongs to, text)`` blocks.

    A comment block belongs to the table header that follows it, or else to the table it
    sits in.  The case files carry their provenance this way (e.g. the calibration of the
    unpublished block properties in ``ch6.toml``).
    """
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    out, block, current = [], [], "file header"
    for ln in lines + [""]:
        s = ln.strip()
        if s.startswith("#"):
            block.append(s.lstrip("#").strip())
            continue
        if block:
            m = re.match(r"\[([^\]]+)\]", s)
            owner = m.group(1) if m else current
            out.append((owner, " ".join(b for b in block if b)))
            block = []
        m = re.match(r"\[([^\]]+)\]", s)
        if m:
            current = m.group(1)
    return [(o, t) for o, t in out if t]


@section("case", "The case and the model")
def case_section(ctx: ReportContext) -> Section:
    c = ctx.case
    st = None if c.is_modal else ctx.structure  # a modal case has no M and K
    body = [f"**{c.name}**: {c.description}."]
    rows = []
    if c.lattice is not None:
        for k, v in _flatten(c.lattice.to_dict()):
            if k == "block.mass" or k == "block.inertia_x" or k == "block.inertia_y" \
                    or isinstance(v, float):
                v = num(float(v), 5)
            rows.append([f"structure.{k}", "-" if v is None else str(v),
                         _UNITS.get(k.rsplit(".", 1)[-1], "")])
    elif c.model_file:
        rows.append(["structure.path", c.model_file, ""])
    elif c.is_modal:
        rows.append(["structure.modal_file", c.modal_file, ""])
    dofs = str(st.n_dof) if st is not None else "- (modal case: shapes at its DOFs only)"
    if ctx.ch6_layout:
        dofs += f" (report Ch. VI: {ctx.reference('ch6_structure')['n_dof']})"
    rows += [["degrees of freedom", dofs, ""],
             ["modes computed / controlled", f"{c.n_modes} / {c.controlled_modes}", ""]]
    if c.actuators:
        from imsc_opt.actuators import format_actuators

        nodes = ""
        if st is not None and st.dof_map is not None:
            nodes = ", ".join(str(st.dof_map.grid_node(i, j)) for i, j, _ in c.actuators)
        rows += [["actuators (i, j, k)", format_actuators(c.actuators), ""],
                 ["actuator nodes", nodes, ""],
                 ["actuator bounds M", ", ".join(num(b) for b in c.actuator_bounds), "lbf"]]
    if c.impulse_node is not None:
        rows.append(["initial condition",
                     f"impulse {num(c.impulse_magnitude)} at node {c.impulse_node} "
                     f"(DOF type {c.impulse_dof})", "lbf s"])
    if c.actuator_dofs:
        rows.append(["actuators (grid, component)", "; ".join(f"{g},{k}" for g, k in
                                                              c.actuator_dofs), ""])
    rows += [["LQR rho = R w^2", num(c.lqr_rho), ""],
             ["structural damping ratio", num(c.structural_damping), ""],
             ["LQR horizon", num(c.horizon), "s"],
             ["minimum-fuel horizon", num(c.minfuel_horizon)
              + (" (the largest modal minimum time)" if not c.minfuel_horizon else ""), "s"]]
    body.append(Table(["parameter", "value", "unit"], rows,
                      caption=f"Parameters of case {c.name} (units: inch, lbf, second).",
                      align="<<<"))
    notes = case_file_notes(ctx.case_file) if ctx.case_file else []
    if notes:
        body.append(f"Notes in the case file `{ctx.case_file.name}`, by the table they "
                    "annotate:")
        body.append("\n".join(f"- `[{o}]` {t}" if o != "file header" else f"- {t}"
                              for o, t in notes))
    if c.lattice is not None:
        body.append("The block mass and inertias are not in the report; the default case "
                    "uses values fitted to the twelve Table 6.1 frequencies "
                    "(`imsc-opt calibrate`; the documentation's CR-3760 findings, \"The "
                    "block properties and Table 6.1\").  Section 4 gives the residual mode by "
                    "mode.")
    return Section("The case and the model", body)
