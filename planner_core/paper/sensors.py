"""Range sensors, the sensing vector and the gap vector (§5.1, (23)–(24), Figure 8).

``n`` sensors (12 in the paper) share the range ``sr`` and each covers ``360°/n``. Sensor i
(0-based here, i + 1 in the paper) covers the bearings [i·Δ, (i+1)·Δ) measured clockwise from
the +y axis, which is the angle of (24): α = atan((Ox − Wpx) / (Oy − Wpy)). So with the
obstacle straight ahead along +y, sensors 1, 2, 11 and 12 of the paper fire (Figure 8).

Instead of testing obstacle grid points one by one, a sensor's reading is exact: the distance
from the robot to the part of the obstacles inside the sensor's cone (a circular sector of
radius sr), or ``sr`` when the cone is empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import shapely
from numpy.typing import NDArray

from planner_core.geometry.obstacles import Obstacles

_ARC_POINTS = 4  # polygon edges per cone arc (see _cones)


def bearing(v: np.ndarray) -> np.ndarray:
    """(24): the bearing of vector(s) v, clockwise from +y, in radians in [0, 2π)."""
    v = np.asarray(v, dtype=float)
    return cast("NDArray[np.float64]", np.mod(np.arctan2(v[..., 0], v[..., 1]), 2 * np.pi))


def heading_of_bearing(b: np.ndarray | float) -> np.ndarray:
    """Unit vector(s) for bearing(s) b (clockwise from +y)."""
    b = np.asarray(b, dtype=float)
    return np.stack([np.sin(b), np.cos(b)], axis=-1)


def sector_of(b: np.ndarray | float, n: int) -> np.ndarray:
    """Index (0-based) of the sensor whose cone contains bearing b."""
    return (np.floor(np.mod(b, 2 * np.pi) / (2 * np.pi / n)).astype(int)) % n


def gap_vector(vs: np.ndarray) -> np.ndarray:
    """Vg(i) = NOT(Vs(i) OR Vs(i + 1)), cyclic: gap i is free when cones i and i + 1 are.

    Gap i points along the bearing (i + 1)·Δ, the border between the two cones.
    """
    vs = np.asarray(vs, dtype=bool)
    return cast("NDArray[np.bool_]", ~(vs | np.roll(vs, -1)))


def gap_bearings(n: int) -> np.ndarray:
    """The bearing each gap of :func:`gap_vector` points along."""
    return (np.arange(n) + 1) * (2 * np.pi / n) % (2 * np.pi)


def _cones(p: np.ndarray, n: int, sr: float) -> np.ndarray:
    """The n sensor cones at p as polygons, circumscribing the circular arc (conservative)."""
    width = 2 * np.pi / n
    m = _ARC_POINTS
    # Arc vertices pushed out by 1/cos(half spacing) so the polygon contains the true sector.
    r = sr / np.cos(width / (2 * m))
    cones = []
    for i in range(n):
        t = i * width + np.linspace(0.0, width, m + 1)
        mid = i * width + (np.arange(m) + 0.5) * width / m
        ring = [p]
        ring.append(p + sr * heading_of_bearing(t[0]))
        ring.extend(p + r * heading_of_bearing(mid))
        ring.append(p + sr * heading_of_bearing(t[-1]))
        cones.append(shapely.Polygon(np.asarray(ring)))
    return np.asarray(cones, dtype=object)


@dataclass(frozen=True)
class SensorReading:
    """One reading of all sensors at a position."""

    ranges: np.ndarray  # (n,) distance to the nearest obstacle in each cone, sr when none
    vs: np.ndarray  # (n,) bool sensing vector
    vg: np.ndarray  # (n,) bool gap vector


def sense(view: Obstacles, p: np.ndarray, k: int, n: int, sr: float) -> SensorReading:
    """Read the n range sensors at p against static and (iteration k) dynamic obstacles."""
    p = np.asarray(p, dtype=float)
    ranges = np.full(n, float(sr))
    near = view.nearby(p, k, sr)
    if near:
        cones = _cones(p, n, sr)
        obs = np.asarray(near, dtype=object)
        ci, oi = np.nonzero(shapely.intersects(cones[:, None], obs[None, :]))
        if ci.size:
            parts = shapely.intersection(cones[ci], obs[oi])
            d = shapely.distance(shapely.points(p), parts)
            d = np.where(np.isnan(d), sr, d)
            np.minimum.at(ranges, ci, d)
    ranges = np.minimum(ranges, sr)
    vs = ranges < sr
    return SensorReading(ranges=ranges, vs=vs, vg=gap_vector(vs))
