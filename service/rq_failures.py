"""The reason an RQ job failed, as one line (shared by the job and sweep queues).

Its own module so that :mod:`service.queue` and :mod:`service.sweeps.store` both use it
without importing each other (which would be an import circle).
"""

from __future__ import annotations

from rq.job import Job


def last_failure(job: Job) -> str:
    """The last line of the job's latest exception, or "unknown reason"."""
    text = ""
    try:
        res = job.latest_result()
        if res is not None and res.exc_string:
            text = res.exc_string
    except Exception:  # pragma: no cover - older result formats
        pass
    if not text:
        text = getattr(job, "exc_info", None) or ""
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1].rstrip(";") if lines else "unknown reason"
