"""A worker process: ``pathchase worker --queue URL`` (or ``python -m service.worker URL``).

An RQ :class:`~rq.Worker` (a fork per job, the "work-horse") on the ``pathchase`` queue with
JSON serialisation, short monitoring intervals (a running job's heartbeat every 5 s, registry
maintenance every 10 s), numba compiled once before the first fork, and two additions:

* a work-horse dies with its worker (``PR_SET_PDEATHSIG``), so killing a worker never leaves a
  job running unsupervised;
* after RQ handles a failed attempt (a killed work-horse, a stopped job) the job record is
  brought in line at once (:func:`service.queue.reconcile`);
* Redis going away is a pause: the connection retries every command for about a minute
  (:func:`service.queue.connect`), so a restart of Redis goes unnoticed by the job running. A
  longer outage ends RQ's ``work()`` with the error; then this worker stops its work-horse,
  waits for Redis (backoff, forever), hands the job back (:func:`service.queue.abandon`: RQ
  re-queues it) and starts a new round. The process never exits because of Redis.
"""

from __future__ import annotations

import logging
import os
import sys
import time
import redis
from rq import Queue, Worker
from rq.executions import Execution
from rq.job import Job
from rq.registry import StartedJobRegistry
from rq.serializers import JSONSerializer

from service import logs, queue as q
from service.procutil import die_with_parent, libc
from service.settings import Settings, get_settings

log = logging.getLogger("pathchase.worker")


class PathchaseWorker(Worker):
    settings: Settings

    def main_work_horse(self, job: Job, queue: Queue) -> None:
        # In the forked work-horse: die with the worker (the flag is not inherited by fork).
        die_with_parent(expected_parent=self._pathchase_parent)
        super().main_work_horse(job, queue)

    def fork_work_horse(self, job: Job, queue: Queue) -> None:
        self._pathchase_parent = os.getpid()
        self._pathchase_job_id: str | None = job.id  # known without Redis, should Redis go away
        super().fork_work_horse(job, queue)

    def monitor_work_horse(self, job: Job, queue: Queue, execution: Execution) -> None:
        super().monitor_work_horse(job, queue, execution)
        self._pathchase_job_id = None  # handled: nothing to hand back any more

    def unsubscribe(self) -> None:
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

    def handle_job_failure(self, job: Job, queue: Queue, started_job_registry: StartedJobRegistry | None = None,
                           exc_string: str = "", execution: Execution | None = None) -> None:
        super().handle_job_failure(job, queue, started_job_registry=started_job_registry,
                                   exc_string=exc_string, execution=execution)
        if getattr(self, "is_horse", False):
            return
        try:
            q.reconcile(self.connection, q.make_queue(self.connection, self.settings), self.settings, job.id,
                        reason=exc_string or None)
        except Exception:  # never let bookkeeping kill the worker
            log.exception("could not update the job record", extra={"job_id": job.id})


def wait_for_redis(conn: redis.Redis, timeout: float | None = 60.0) -> None:
    """Until Redis answers (``timeout`` None: forever), with backoff from 0.1 s to 5 s."""
    deadline = None if timeout is None else time.monotonic() + timeout
    delay = 0.1
    while True:
        try:
            conn.ping()
            return
        except (redis.ConnectionError, redis.TimeoutError):  # BusyLoadingError: Redis loading its AOF
            if deadline is not None and time.monotonic() > deadline:
                raise
            time.sleep(delay)
            delay = min(5.0, delay * 2)


def _stop_horse(worker: PathchaseWorker) -> str | None:
    """After ``work()`` died of a Redis error: stop the work-horse if one is still running, and
    say which job it ran (``None``: none)."""
    job_id: str | None = getattr(worker, "_pathchase_job_id", None)  # not from Redis: it is away
    if worker.horse_pid:
        try:
            worker.kill_horse()
            worker.wait_for_horse()
        except Exception:  # already gone
            pass
    return job_id


def run_worker(url: str, *, settings: Settings | None = None, burst: bool = False, name: str | None = None) -> None:
    """Run a worker on the queue at ``url`` until SIGTERM (or, ``burst``, the queue is empty)."""
    settings = settings or get_settings()
    logs.setup(settings.log_level)
    from planner_core.planners.registry import warm_up

    # JIT (or load from numba's cache) every planner's kernels and the geodesics' once here:
    # every forked work-horse inherits the compiled code instead of loading it per job
    warm_up()
    import planner_core.simulation.loop  # noqa: F401  (imported once, before the forks)
    import service.sweeps.tasks  # noqa: F401  (and what a sweep batch needs: scoring, geodesics)
    import planner_core.suites.scoring, planner_core.geometry.geodesic  # noqa: F401,E401
    import gc

    get_settings()  # read once; the work-horses inherit it
    libc()  # loaded once; every work-horse calls prctl
    gc.collect()
    gc.freeze()  # a work-horse's collections then skip (and do not copy-on-write) the inherited heap
    conn = q.connect(url)
    wait_for_redis(conn)  # at start: a wrong URL is the user's to fix (exit 3), not to wait for
    rounds = 0
    while True:
        worker = _make_worker(conn, settings, name if rounds == 0 else None)
        rounds += 1
        log.info("worker %s on %s", worker.name, q.QUEUE_NAME)
        try:
            worker.work(burst=burst, logging_level=settings.log_level.upper())
            return
        except (redis.ConnectionError, redis.TimeoutError) as exc:
            job_id = _stop_horse(worker)
            log.error("lost Redis (%s: %s): waiting for it, then going on", type(exc).__name__, exc,
                      extra={"job_id": job_id} if job_id else None)
            wait_for_redis(conn, timeout=None)
            if job_id:
                try:
                    q.abandon(conn, q.make_queue(conn, settings), settings, job_id,
                              reason="its worker lost Redis for longer than its retries")
                except Exception:  # the reaper re-queues it after PATHCHASE_DEAD_WORKER_S
                    log.exception("could not hand the job back", extra={"job_id": job_id})


def _make_worker(conn: redis.Redis, settings: Settings, name: str | None) -> PathchaseWorker:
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
    return worker


def main(argv: list[str] | None = None) -> None:
    """``python -m service.worker REDIS_URL`` (what ``pathchase serve`` spawns)."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        sys.stderr.write("usage: python -m service.worker REDIS_URL\n")
        raise SystemExit(2)
    if os.environ.get("PATHCHASE_PARENT_PID"):
        die_with_parent(expected_parent=int(os.environ["PATHCHASE_PARENT_PID"]))
    run_worker(argv[0])


if __name__ == "__main__":
    main()
