"""The gap atlas: the decomposition gap mapped over the designs a user could choose.

:mod:`~imsc_opt.atlas.plan` lists the points, :mod:`~imsc_opt.atlas.point` evaluates one,
:mod:`~imsc_opt.atlas.run` runs them on dask (resuming a killed run from its output) and
:mod:`~imsc_opt.atlas.summary` turns the table into the report ``reports/gap_atlas.md``.
"""
