"""A worker process: ``pathchase worker --queue URL`` (or ``python -m service.worker URL``).

An RQ :class:`~rq.Worker` (a fork per job, the "work-horse") on the ``pathchase`` queue with
JSON serialisation, short monitoring intervals (a running job's heartbeat every 5 s, registry
maintenance every 10 s), numba compiled once before the first fork, and two additions:

* a work-horse dies with its worker (``PR_SET_PDEATHSIG``), so killing a worker never leaves a
  job running unsupervised;
* after RQ handles a failed attempt (a killed work-horse, a stopped job) the job record is
  brought in line at once (:func:`service.queue.reconcile`).
"""

from __future__ import annotations

import logging
import os
import sys
import time

from rq import Worker
from rq.serializers import JSONSerializer

from service import logs, queue as q
from service.procutil import die_with_parent, libc
from service.settings import Settings, get_settings

log = logging.getLogger("pathchase.worker")


class PathchaseWorker(Worker):
    settings: Settings

    def main_work_horse(self, job, queue):  # type: ignore[override]
        # In the forked work-horse: die with the worker (the flag is not inherited by fork).
        die_with_parent(expected_parent=self._pathchase_parent)
        return super().main_work_horse(job, queue)

    def fork_work_horse(self, job, queue):  # type: ignore[override]
        self._pathchase_parent = os.getpid()
        return super().fork_work_horse(job, queue)

    def unsubscribe(self) -> None:  # type: ignore[override]
        # RQ unsubscribes first and then stops the pubsub thread; with redis-py 8.2 that thread,
        # no longer subscribed, waits up to 60 s for a subscription and stop() joins it without a
        # timeout: a worker then takes a minute to exit. Stop the thread first, then unsubscribe
        # (the server's reply wakes it up), and wait at most 2 s.
        thread = self.pubsub_thread
        if not thread:
            return
        try:
            thread.stop(timeout=0.01)
        except TypeError:  # pragma: no cover - a redis-py without stop(timeout)
            thread._running.clear()
        try:
            self.pubsub.unsubscribe()
        except Exception:  # the connection may already be gone
            pass
        thread.join(timeout=2)
        try:
            self.pubsub.close()
        except Exception:  # pragma: no cover
            pass

    def handle_job_failure(self, job, queue, started_job_registry=None, exc_string="", execution=None):  # type: ignore[override]
        super().handle_job_failure(job, queue, started_job_registry=started_job_registry,
                                   exc_string=exc_string, execution=execution)
        if getattr(self, "is_horse", False):
            return
        try:
            q.reconcile(self.connection, q.make_queue(self.connection, self.settings), self.settings, job.id,
                        reason=exc_string or None)
        except Exception:  # never let bookkeeping kill the worker
            log.exception("could not update the job record", extra={"job_id": job.id})


def wait_for_redis(conn, timeout: float = 60.0) -> None:
    import redis

    deadline = time.monotonic() + timeout
    while True:
        try:
            conn.ping()
            return
        except (redis.ConnectionError, redis.TimeoutError, redis.BusyLoadingError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def run_worker(url: str, *, settings: Settings | None = None, burst: bool = False, name: str | None = None) -> None:
    settings = settings or get_settings()
    logs.setup(settings.log_level)
    from planner_core.optimiser import warm_up

    warm_up()  # JIT once here; every forked work-horse inherits the compiled code
    import planner_core.simulation  # noqa: F401  (imported once, before the forks)
    from planner_core.baselines import warm_up as warm_baselines

    warm_baselines()  # the baselines' kernels too: a sweep batch of apf runs would load them per fork
    import service.sweep_tasks  # noqa: F401  (and what a sweep batch needs: scoring, geodesics)
    import planner_core.scoring, planner_core.geodesic  # noqa: F401,E401
    import gc

    get_settings()  # read once; the work-horses inherit it
    libc()  # loaded once; every work-horse calls prctl
    gc.collect()
    gc.freeze()  # a work-horse's collections then skip (and do not copy-on-write) the inherited heap
    conn = q.connect(url)
    wait_for_redis(conn)
    worker = PathchaseWorker(
        [q.QUEUE_NAME],
        connection=conn,
        name=name,
        serializer=JSONSerializer,
        default_result_ttl=-1,
        job_monitoring_interval=q.JOB_MONITORING_S,
        maintenance_interval=q.MAINTENANCE_S,
        worker_ttl=q.WORKER_TTL_S,
    )
    worker.settings = settings
    log.info("worker %s on %s", worker.name, q.QUEUE_NAME)
    worker.work(burst=burst, logging_level=settings.log_level.upper())


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        sys.stderr.write("usage: python -m service.worker REDIS_URL\n")
        raise SystemExit(2)
    die_with_parent(expected_parent=int(os.environ["PATHCHASE_PARENT_PID"])) if os.environ.get("PATHCHASE_PARENT_PID") else None
    run_worker(argv[0])


if __name__ == "__main__":
    main()
