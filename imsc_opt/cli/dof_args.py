"""The DOF flags shared by the commands that design on a case (``lqr``, ``minfuel``,
``gap``): ``--actuator-dofs`` and ``--impulse-dof``, parsed and validated by
:func:`imsc_opt.cases.with_dofs` (as in a case file)."""

from __future__ import annotations


def add_dof_arguments(p) -> None:
    """Add ``--actuator-dofs G,K;...`` and ``--impulse-dof G,K[;...]`` to a parser."""
    p.add_argument("--actuator-dofs", metavar="G,K;...", help="actuators at DOFs (grid, "
                   "component 1-6 for a modal case, node, DOF type 1-3 otherwise), instead "
                   "of the case's")
    p.add_argument("--impulse-dof", metavar="G,K[;...]", help="initial condition: the case's "
                   "impulse magnitude at this DOF (split equally among several)")


def dof_case(case, actuator_dofs: str | None = None, impulse_dof: str | None = None):
    """The case (name, path or :class:`~imsc_opt.cases.Case`) with the flags applied;
    the case unchanged (not even loaded) when neither flag is given."""
    if actuator_dofs is None and impulse_dof is None:
        return case
    from imsc_opt.cases import Case, load_case, with_dofs

    c = case if isinstance(case, Case) else load_case(case)
    return with_dofs(c, actuator_dofs, impulse_dof)
