"""Sweeps (spec §10): an experiment as one request, run as batches on the workers.

By responsibility:

* :mod:`~service.sweeps.spec`: the request model, its limits, the run count from the axes'
  lengths (checked before anything is expanded);
* :mod:`~service.sweeps.documents`: a run's scenario document (JSON patching);
* :mod:`~service.sweeps.plan`: the expanded sweep (:class:`Plan`: any run's document from its
  index), expansion and up-front validation;
* :mod:`~service.sweeps.batches`: the runtime estimate and the batch plan;
* :mod:`~service.sweeps.rows`: run rows, grouped bench rows, CSV;
* :mod:`~service.sweeps.models`: the API's answers;
* :mod:`~service.sweeps.store`: Redis keys, admission against the queue limit, progress,
  cancel, delete, retention;
* :mod:`~service.sweeps.tasks`: what a worker runs (a batch; a run's full result);
* :mod:`~service.sweeps.results`: the API side of a run's full result (cached, computed by a
  worker).

The pure modules (spec, documents, plan, batches, rows) import neither Redis nor RQ.
"""

from __future__ import annotations

from service.sweeps.batches import estimate_run_s, plan_batches
from service.sweeps.plan import Plan, expand, prepare, validate
from service.sweeps.rows import failed_row, group_keys, group_rows, run_row, runs_csv
from service.sweeps.spec import MAX_RUNS, MAX_SCENARIOS, SweepError, SweepSpec, parse_spec

__all__ = ["MAX_RUNS", "MAX_SCENARIOS", "Plan", "SweepError", "SweepSpec", "estimate_run_s", "expand", "failed_row",
           "group_keys", "group_rows", "parse_spec", "plan_batches", "prepare", "run_row", "runs_csv", "validate"]
