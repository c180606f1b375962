"""IPOPT options and status checks shared by the NLP transcriptions.
"""

from __future__ import annotations

from imsc_opt.errors import SolverError

#: IPOPT options of the multiple-shooting NLP (silent; it is an LP, so constant
#: derivatives; tol 1e-10 on the scaled KKT error)
IPOPT_LP_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                     "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
                     "ipopt.hessian_constant": "yes", "ipopt.jac_c_constant": "yes",
                     "ipopt.jac_d_constant": "yes", "ipopt.mu_strategy": "adaptive",
                     "ipopt.max_iter": 1000}


#: IPOPT options of the switch-time NLP: tight (switch times are compared at 1e-8), and
#: ``bound_relax_factor = 0`` (IPOPT otherwise relaxes ``d >= 0`` by 1e-8, which would
#: let a duration go negative by exactly the size of the tolerance we need)
IPOPT_SWITCH_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                         "ipopt.tol": 1e-13, "ipopt.constr_viol_tol": 1e-13,
                         "ipopt.dual_inf_tol": 1e-11, "ipopt.compl_inf_tol": 1e-13,
                         "ipopt.acceptable_iter": 0, "ipopt.bound_relax_factor": 0.0,
                         "ipopt.max_iter": 500}


#: terminal residual (relative to the state scale) above which a solution is refused
RESIDUAL_TOL = 1e-9


def _ipopt_options(defaults: dict, solver_options: dict | None) -> dict:
    opts = dict(defaults)
    for k, v in (solver_options or {}).items():
        opts[k if "." in k or k in ("print_time", "expand") else f"ipopt.{k}"] = v
    return opts


def _check_stats(stats: dict, what: str) -> str:
    status = str(stats.get("return_status", "unknown"))
    if not stats.get("success", False):
        raise SolverError(f"CasADi/ipopt ({what}) ended with status {status!r}; "
                          "no solution returned")
    return status
