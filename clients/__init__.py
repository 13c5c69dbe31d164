"""pathchase clients: the ``pathchase`` command line (``clients.cli``) and, later, the Python
client of the REST service.

Kept light on purpose: importing ``clients`` must not import numpy, shapely or planner_core, so
that a machine that only talks to a server needs none of the numerics.
"""

from typing import Any as _Any


def __getattr__(name: str) -> _Any:
    # Lazy: `clients.plot` imports the drawing module (and matplotlib) only when first used.
    if name == "plot":
        from clients.render import plot

        return plot
    raise AttributeError(f"module 'clients' has no attribute {name!r}")
