"""Batches queued by an earlier release name their task ``service.sweep_tasks.run_batch``: this
name stays so that they still run after an upgrade. New batches name
:func:`service.sweeps.tasks.run_batch`."""

from service.sweeps.tasks import run_batch

__all__ = ["run_batch"]
