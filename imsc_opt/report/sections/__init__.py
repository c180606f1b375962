"""The sections of ``imsc-opt report``, one module each, registered in reading order.

Importing this package imports every module of :data:`SECTION_MODULES` in that order; each
registers its section function with :func:`imsc_opt.report.document.section`, so the
order of this list is the order of the report (a submodule imported on its own imports
this package first).
"""

import importlib

#: the section modules, in the report's order
SECTION_MODULES = (
    "case",
    "structure",
    "participation",
    "table_6_1",
    "lqr",
    "verification",
    "actuators",
    "table_6_2",
    "minfuel",
    "state_plane",
    "switching",
    "gap",
    "fuel_vs_tf",
    "atlas",
    "sensitivity",
    "robust",
)

for _name in SECTION_MODULES:
    importlib.import_module(f"{__name__}.{_name}")
