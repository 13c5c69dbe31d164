"""Geometry: the obstacle query engine (``obstacles``), exact segment visibility on packed arrays
(``segment_visibility``) and shortest paths round obstacles (``geodesic``). Imports only the
documents layer."""
