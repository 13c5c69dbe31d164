"""Prometheus metrics, read from Redis at scrape time so that every API replica reports the
same numbers for the whole fleet (workers record into Redis, see :mod:`service.store`):

* ``pathchase_jobs{status}``: jobs stored, by status
* ``pathchase_queue_depth``: jobs waiting in the queue
* ``pathchase_workers``: RQ workers on the queue whose last heartbeat (every 5 s) is at most
  ``WORKER_STALE_S`` (15 s) old: a killed worker stops counting within that
* ``pathchase_job_duration_seconds``: histogram, start of the last attempt to the terminal state
* ``pathchase_queue_wait_seconds``: histogram, acceptance to the first start
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from prometheus_client import CollectorRegistry, generate_latest
from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily
from prometheus_client.exposition import CONTENT_TYPE_LATEST

from service import queue as q
from service import store
from service.models import STATUSES

CONTENT_TYPE = CONTENT_TYPE_LATEST


async def gather(aredis: Any, queue_key: str) -> dict[str, Any]:
    async with aredis.pipeline(transaction=False) as pipe:
        pipe.hgetall(store.K_COUNTS)
        pipe.llen(queue_key)
        pipe.smembers(q.QUEUE_WORKERS_KEY)
        pipe.hgetall(store.k_hist(store.HIST_JOB))
        pipe.hgetall(store.k_hist(store.HIST_WAIT))
        counts, depth, members, job_h, wait_h = await pipe.execute()
    workers = 0
    if members:
        # RQ keeps a dead worker's registration until its key expires (WORKER_TTL_S + 60 s):
        # count only the workers whose heartbeat is fresh
        async with aredis.pipeline(transaction=False) as pipe:
            for key in members:
                pipe.hget(key, "last_heartbeat")
            beats = await pipe.execute()
        now = datetime.now(UTC)
        workers = sum(1 for b in beats if b is not None and _age(b, now) <= q.WORKER_STALE_S)
    return {"counts": counts, "depth": depth, "workers": workers, "job": job_h, "wait": wait_h}


def _age(beat: bytes, now: datetime) -> float:
    try:
        when = datetime.fromisoformat(beat.decode().replace("Z", "+00:00"))
    except ValueError:
        return float("inf")
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return (now - when).total_seconds()


def _hist(name: str, doc: str, raw: dict[bytes, bytes]) -> HistogramMetricFamily:
    values = {k.decode(): v.decode() for k, v in raw.items()}
    buckets = [(store.bucket_label(le), float(values.get(store.bucket_label(le), 0))) for le in store.BUCKETS]
    return HistogramMetricFamily(name, doc, buckets=buckets, sum_value=float(values.get("sum", 0)))


class _Snapshot:
    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    def collect(self) -> Any:
        d = self.data
        counts = {k.decode(): int(v) for k, v in d["counts"].items()}
        jobs = GaugeMetricFamily("pathchase_jobs", "Jobs stored, by status.", labels=["status"])
        for status in STATUSES:
            jobs.add_metric([status], max(0, counts.get(status, 0)))
        yield jobs
        yield GaugeMetricFamily("pathchase_queue_depth", "Jobs waiting in the queue.", value=int(d["depth"]))
        yield GaugeMetricFamily("pathchase_workers", "Workers registered on the queue.", value=int(d["workers"]))
        yield _hist("pathchase_job_duration_seconds", "Duration of a job's last attempt to its terminal state.", d["job"])
        yield _hist("pathchase_queue_wait_seconds", "Time from acceptance to a job's first start.", d["wait"])


def render(data: dict[str, Any]) -> bytes:
    registry = CollectorRegistry(auto_describe=False)
    registry.register(_Snapshot(data))  # type: ignore[arg-type]
    return generate_latest(registry)
