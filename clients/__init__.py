"""pathchase clients: the ``pathchase`` command line (``clients.cli``) and, later, the Python
client of the REST service.

Kept light on purpose: importing ``clients`` must not import numpy, shapely or planner_core, so
that a machine that only talks to a server needs none of the numerics.
"""
