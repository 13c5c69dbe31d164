"""Size limits of the documents, so that one request cannot exhaust a worker, and the schema ids."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Final

SCENARIO_SCHEMA: Final = "pathchase.scenario/1"
RESULT_SCHEMA: Final = "pathchase.result/1"


@dataclass(frozen=True)
class Limits:
    """Size limits of a scenario document, so that one request cannot exhaust a worker."""

    static_obstacles: int = 5000
    dynamic_obstacles: int = 500
    polygon_vertices: int = 1000  # per polygon
    total_vertices: int = 500_000  # all obstacles; a circle counts CIRCLE_SEGMENTS, a rectangle 4
    max_iterations: int = 100_000
    # (max_iterations + 1) * (dynamic obstacles + 2): points a result (and its progress events)
    # may record; keeps one result document under ~100 MB of JSON
    recorded_points: int = 2_000_000
    coordinate: float = 1e6  # |any coordinate, length or speed|
    swarm_size: int = 1000  # pso_particles, ba_bats
    optimiser_iterations: int = 1000  # pso_iterations, ba_iterations
    evaluations_per_move: int = 1_000_000  # pso_particles * pso_iterations * ba_bats * ba_iterations
    n_sensors: int = 360
    name_length: int = 200
    seed: int = 2**63 - 1  # fits a signed 64-bit column

    def as_dict(self) -> dict[str, int | float]:
        """Every limit by its field name."""
        return asdict(self)


LIMITS = Limits()

# Segments of the regular polygon that stands for a circle (world geometry and vertex budget).
CIRCLE_SEGMENTS = 64
