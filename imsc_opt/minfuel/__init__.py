"""Closed-form minimum-fuel modal controls of the IMSC method (report Ch. V, App. B-D).

Every function is pure: inputs in, a :class:`~imsc_opt.minfuel.plan.Plan` out; no solver.
"""
