"""The reason an RQ job failed, as one line (shared by the job and sweep queues).

Its own module so that :mod:`service.queue` and :mod:`service.sweeps.store` both use it
without importing each other (which would be an import circle).
"""

from __future__ import annotations

import os
import re

from rq.job import Job

_HORSE_DIED = re.compile(r"waitpid returned (\d+)")


def _how_it_ended(line: str) -> str:
    """``line``, with RQ's raw wait status of a work-horse that exited by itself said in words
    (as a planner calling ``os._exit`` makes it; RQ itself names a signal that killed one)."""
    m = _HORSE_DIED.search(line)
    if m is None or not os.WIFEXITED(int(m.group(1))):
        return line
    return f"{line} (the process running it exited with status {os.WEXITSTATUS(int(m.group(1)))}: os._exit or a crash)"


def last_failure(job: Job) -> str:
    """The last line of the job's latest exception (a work-horse's death said in words), or
    "unknown reason"."""
    text = ""
    try:
        res = job.latest_result()
        if res is not None and res.exc_string:
            text = res.exc_string
    except Exception:  # pragma: no cover - older result formats
        pass
    if not text:
        text = getattr(job, "exc_info", None) or ""
    return _in_words(str(text)) or "unknown reason"


def failure_reason(job: Job, reason: str | None = None) -> str:
    """Why the job failed, as one line: ``reason`` (the text a worker handed over as the job
    failed) or else :func:`last_failure`, a work-horse's death said in words either way."""
    return (_in_words(reason) if reason else None) or last_failure(job)


def _in_words(text: str) -> str | None:
    """The last non-blank line of ``text`` (a traceback's: the exception), said in words by
    :func:`_how_it_ended`; ``None`` when there is none."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return _how_it_ended(lines[-1].rstrip(";")) if lines else None
