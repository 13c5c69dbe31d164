"""A sweep's rows: one per run (from its result, or failed), grouped bench rows (docs/benchmarks.md#metrics), CSV."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from service.sweeps.plan import Plan

#: The run row (``GET /v1/sweeps/{id}/runs``): docs/sweeps.md's fields first, then the rest of the score.
RUN_FIELDS: tuple[str, ...] = (
    "index", "scenario", "seed", "outcome", "capture_iteration", "lower_bound", "capture_ratio", "path_length",
    "collisions", "elapsed_s",
)
SCORE_FIELDS: tuple[str, ...] = (
    "planner", "knowledge", "aim", "iterations", "success", "target_collisions", "planner_collisions", "path_ratio",
    "final_distance", "reference_length", "reference_kind", "static_target", "smoothness_deg", "min_clearance", "obstacles", "static_obstacles",
    "dynamic_obstacles", "iteration_ms", "modes", "error",
)


def run_row(plan: Plan, index: int, result: Mapping[str, Any], cache: Any = None) -> dict[str, Any]:
    """One run's compact row from its result document (the result itself is not kept).
    ``cache``: a :class:`planner_core.suites.scoring.GeodesicCache` shared by the runs of a batch."""
    from planner_core.suites.scoring import score_result

    rec = score_result(result, cache=cache)
    sc = result["scenario"]
    row: dict[str, Any] = {"index": index, "scenario": sc.get("name"), "seed": sc.get("seed"), "group": plan.group(index),
                           "outcome": rec["outcome"], "capture_iteration": rec["capture_iteration"],
                           "lower_bound": rec["lower_bound"], "capture_ratio": rec["capture_ratio"],
                           "path_length": rec["path_length"], "collisions": rec["collisions"],
                           "elapsed_s": float(result.get("elapsed_s") or 0.0)}
    row.update({k: rec[k] for k in SCORE_FIELDS})
    return row


def has_result(row: Mapping[str, Any]) -> bool:
    """Whether a run row was made from a result (:func:`run_row`; its chase may still have ended
    ``failed``, with the reason in ``error``) rather than for a run without one (:func:`failed_row`)."""
    return row.get("iterations") is not None


def failed_row(plan: Plan, index: int, message: str) -> dict[str, Any]:
    """The row of a run that ended without a result (an error in the run, or its batch failed)."""
    doc = plan.document(index)
    settings = doc.get("planner") or {}
    row: dict[str, Any] = {"index": index, "scenario": doc.get("name", "unnamed"), "seed": doc.get("seed", 0),
                           "group": plan.group(index), **{k: None for k in RUN_FIELDS[3:]}}
    row.update({k: None for k in SCORE_FIELDS})
    row.update(outcome="failed", error=message, success=False, collisions=0, target_collisions=0,
               planner=settings.get("algorithm", "pso-ba"), knowledge=settings.get("knowledge", "sensors"),
               aim=settings.get("aim", "target"))
    return row


def _bench_record(row: Mapping[str, Any]) -> dict[str, Any]:
    """A run row as :func:`planner_core.suites.scoring.summarise` reads it."""
    return {**row, "wall_s": row.get("elapsed_s"), "obstacles": row.get("obstacles") or 0}


def group_rows(plan: Plan, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """docs/benchmarks.md#metrics rows, one per group (scenario set × planner × knowledge × grid point × variant),
    in run order, with ``group``, and means and 95 % bootstrap intervals of the ratios."""
    from planner_core.suites.scoring import summarise, with_intervals

    groups: dict[str, tuple[dict[str, Any], list[dict[str, Any]]]] = {}
    for row in sorted(rows, key=lambda r: r["index"]):
        g = plan.group(int(row["index"]))
        key = json.dumps(g, sort_keys=True)
        groups.setdefault(key, (g, []))[1].append(_bench_record(row))
    out = []
    for g, recs in groups.values():
        planners = {r.get("planner") for r in recs}
        row = {"suite": plan.name, "planner": g.get("planner") or (planners.pop() if len(planners) == 1 else None),
               "group": g, **summarise(recs)}
        out.append(with_intervals(row, recs))
    return out


CSV_FIELDS: tuple[str, ...] = RUN_FIELDS[:3] + ("group",) + RUN_FIELDS[3:] + SCORE_FIELDS


def runs_csv(rows: Sequence[Mapping[str, Any]], group_keys: Sequence[str]) -> str:
    """The run rows as CSV: one line per run, the group values as ``group.<name>`` columns."""
    import csv
    import io

    buf = io.StringIO()
    head = list(RUN_FIELDS[:3]) + [f"group.{k}" for k in group_keys] + list(RUN_FIELDS[3:]) + list(SCORE_FIELDS)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in rows:
        g = r.get("group") or {}
        cells = [r.get(k) for k in RUN_FIELDS[:3]] + [g.get(k) for k in group_keys] + [r.get(k) for k in RUN_FIELDS[3:]]
        cells += [json.dumps(r.get(k), sort_keys=True) if isinstance(r.get(k), (dict, list)) else r.get(k) for k in SCORE_FIELDS]
        w.writerow(["" if c is None else c for c in cells])
    return buf.getvalue()


def group_keys(plan: Plan) -> list[str]:
    return list(plan.group(0)) if plan.total else []
