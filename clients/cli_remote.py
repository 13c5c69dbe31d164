"""The client side of the service (docs/cli.md): ``pathchase submit``, ``status``, ``result``,
``cancel``, ``delete`` and ``jobs``, merged into the ``pathchase`` app by :mod:`clients.cli`.

They talk to a server through :class:`clients.client.PathchaseClient` and never import the
numerics (``planner_core``): the server validates the scenario. Every command takes ``--server``
(else ``PATHCHASE_URL``, else ``http://127.0.0.1:8000``) and ``--token`` (else
``PATHCHASE_API_TOKEN``).

Exit codes: 0 success; 1 the job failed or was cancelled (``submit --wait``: also a run that
ended ``timeout`` or ``failed``, as ``pathchase run``); 2 bad input or usage (an invalid scenario:
one line naming the field, as the server's 422 says; an unknown job id; a request the job's state
does not allow, e.g. the result of a running job); 3 the server could not be reached or refused
the request (connection refused, 401/403, 429 or 503 after the retries, another 5xx).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Annotated, Any, Optional

import typer

if TYPE_CHECKING:
    from clients.client import PathchaseClient
    from clients.models import Job


from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, fail, iteration_bar, read_text

app = typer.Typer()  # merged into the pathchase app by clients.cli
_fail = fail
_read_text = read_text

POLL_INTERVAL_S = 0.25

Server = Annotated[
    Optional[str],
    typer.Option("--server", envvar="PATHCHASE_URL", show_default=False,
                 help="The service's URL (else PATHCHASE_URL, else http://127.0.0.1:8000)."),
]
Token = Annotated[
    Optional[str],
    typer.Option("--token", envvar="PATHCHASE_API_TOKEN", show_default=False, show_envvar=False,
                 help="Bearer token, when the server requires one (else PATHCHASE_API_TOKEN)."),
]
Retries = Annotated[
    int, typer.Option("--retries", min=0, max=20, help="Retries of a request on 429/503 or a network error.")
]
AsJson = Annotated[bool, typer.Option("--json", help="Print JSON on stdout, nothing else.")]
JobId = Annotated[str, typer.Argument(metavar="ID", help="A job id (`pathchase submit`, `pathchase jobs`).", show_default=False)]


def _connect(server: Optional[str], token: Optional[str], retries: int) -> PathchaseClient:
    from clients.client import DEFAULT_URL, PathchaseClient

    url = (server or "").strip() or DEFAULT_URL
    try:
        return PathchaseClient(base_url=url, token=(token or None), max_retries=retries)
    except ValueError as exc:
        _fail(f"--server (or PATHCHASE_URL): {exc}")


@contextmanager
def _remote(pc: PathchaseClient) -> Iterator[SimpleNamespace]:
    """Client errors become one line on stderr and the exit code of docs/cli.md. The body may set
    ``state.job_id`` (named when interrupted while waiting)."""
    from clients import errors as E

    url = pc.base_url
    state = SimpleNamespace(job_id=None)
    try:
        yield state
    except E.UnauthorizedError as exc:
        _fail(f"the server at {url} refused the request ({exc.status_code}: {exc}); "
              "give its token with --token or PATHCHASE_API_TOKEN", EXIT_UNREACHABLE)
    except E.RateLimitedError as exc:
        later = f"; retry in {exc.retry_after:g} s" if exc.retry_after is not None else "; retry later"
        _fail(f"the server at {url} is busy (429: {exc}){later}", EXIT_UNREACHABLE)
    except E.ServiceUnavailableError as exc:
        if exc.status_code is None:
            _fail(f"{exc}; is `pathchase serve` running there? (--server or PATHCHASE_URL)", EXIT_UNREACHABLE)
        _fail(f"the server at {url} is unavailable ({exc.status_code}: {exc})", EXIT_UNREACHABLE)
    except E.InvalidRequestError as exc:  # the scenario's fields, as the server's 422 names them
        _fail(str(exc), EXIT_BAD_INPUT)
    except E.PayloadTooLargeError as exc:
        _fail(f"the scenario is larger than the server accepts (413: {exc})", EXIT_BAD_INPUT)
    except (E.NotFoundError, E.ConflictError) as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    except E.JobError as exc:
        _fail(str(exc), EXIT_FAILED)
    except E.ServerError as exc:
        _fail(f"the server at {url} failed ({exc.status_code}: {exc})", EXIT_UNREACHABLE)
    except E.PathchaseClientError as exc:
        code = f"{exc.status_code}: " if exc.status_code is not None else ""
        _fail(f"the server at {url} answered {code}{exc}", EXIT_UNREACHABLE)
    except KeyboardInterrupt:
        job_id = state.job_id
        tail = f"; job {job_id} goes on on the server (`pathchase cancel {job_id}` stops it)" if job_id else ""
        _fail(f"interrupted{tail}", 130)
    except typer.Exit:
        raise
    except Exception as exc:
        if os.environ.get("PATHCHASE_DEBUG"):
            raise
        _fail(f"internal error: {type(exc).__name__}: {exc} (set PATHCHASE_DEBUG=1 for a traceback)", EXIT_FAILED)


def _print_json(doc: Any) -> None:
    sys.stdout.write(json.dumps(doc, allow_nan=False) + "\n")
    sys.stdout.flush()


def _job_json(job: Job) -> dict[str, Any]:
    return job.model_dump(mode="json", exclude_unset=True)


def _wait(pc: PathchaseClient, job: Job, label: str) -> dict[str, Any]:
    """The result document; a rich progress bar of iterations on stderr when it is a terminal."""
    if not sys.stderr.isatty():
        return pc.wait(job.id, poll_interval=POLL_INTERVAL_S)
    with iteration_bar(label, job.progress.max_iterations) as advance:
        return pc.wait(job.id, on_progress=lambda event: advance(event.iteration, event.max_iterations))


def _summary(doc: dict[str, Any], job_id: str) -> None:
    """``pathchase run``'s summary, from the result document (no planner_core here)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    outcome = str(doc.get("outcome", "?"))
    colour = {"captured": "green", "timeout": "yellow", "failed": "red"}.get(outcome, "white")
    name = (doc.get("scenario") or {}).get("name", "unnamed")
    head = f"[bold {colour}]{outcome}[/] after {doc.get('iterations', '?')} iterations"
    if doc.get("capture_iteration") is not None:
        head += f" (capture at iteration {doc['capture_iteration']})"
    elapsed = doc.get("elapsed_s")
    took = f" in {elapsed:.3f} s" if isinstance(elapsed, (int, float)) else ""
    # the scenario's name and the error are the user's and a planner's words: never markup
    console.print(f"{escape(str(name))}: {head}{took} (job {job_id})", highlight=False, soft_wrap=True)
    metrics = doc.get("metrics") or {}
    table = Table(box=None, pad_edge=False)
    for col in ("robot", "path length", "smoothness (deg)", "min clearance", "collisions"):
        table.add_column(col, justify="left" if col == "robot" else "right")

    def num(value: Any, fmt: str) -> str:
        return "-" if not isinstance(value, (int, float)) else format(value, fmt)

    for robot in ("chaser", "target"):
        m = metrics.get(robot) or {}
        table.add_row(robot, num(m.get("path_length"), ".2f"), num(m.get("smoothness_deg"), ".1f"),
                      num(m.get("min_clearance"), ".3f"), str(m.get("collisions", "-")))
    console.print(table)
    if doc.get("error"):
        console.print(f"[red]reason:[/] {escape(str(doc['error']))}", highlight=False)


def _when(value: Optional[datetime]) -> str:
    if value is None:
        return "-"
    if value.tzinfo is not None:
        value = value.astimezone(timezone.utc)
    return value.strftime("%Y-%m-%d %H:%M:%S UTC")


def _progress(job: Job) -> str:
    p = job.progress
    return f"{p.iteration}/{p.max_iterations}" if p.max_iterations else str(p.iteration)


def _load_document(file: str, seed: Optional[int]) -> bytes:
    text = _read_text(file)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        _fail(f"{file}: not valid JSON: {exc}")
    if not isinstance(doc, dict):
        _fail(f"{file}: a scenario document is a JSON object, not {type(doc).__name__}")
    if seed is None:
        return text.encode("utf-8")  # as written: the server's 422 names the field
    doc["seed"] = seed  # validated by the server with the rest
    return json.dumps(doc).encode("utf-8")


@app.command()
def submit(
    file: Annotated[Optional[str], typer.Argument(metavar="FILE", help="Scenario JSON file ('-' reads stdin).", show_default=False)] = None,
    scenario: Annotated[Optional[str], typer.Option("--scenario", "-s", help="Submit the server's built-in scenario NAME instead of FILE.")] = None,
    wait: Annotated[bool, typer.Option("--wait", "-w", help="Wait for the end (a progress bar on stderr when it is a terminal).")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON on stdout, nothing else: the result document with --wait, else the job record.")] = False,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Override the scenario's seed.")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="With --wait: also write the result document to this file.")] = None,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """Submit a scenario to the service; prints the job id (with --wait: the run's summary).

    Exit 0 queued (with --wait: captured), 1 the job failed or was cancelled (with --wait: or the run ended timeout/failed), 2 an invalid scenario, 3 the server unreachable or refusing."""
    if (file is None) == (scenario is None):
        _fail("give either a scenario FILE or --scenario NAME (a built-in scenario of the server)")
    if out is not None and not wait:
        _fail("--out needs --wait (the result exists once the job has succeeded)")
    if out is not None and not out.parent.is_dir():
        _fail(f"--out: directory {str(out.parent)!r} does not exist")
    body = _load_document(file, seed) if file is not None else None
    pc = _connect(server, token, retries)
    with pc, _remote(pc) as state:
        if body is None:
            doc = pc.scenario(scenario or "")
            if seed is not None:
                doc["seed"] = seed
            body = json.dumps(doc).encode("utf-8")
        job = pc.submit(body)
        if not wait:
            if as_json:
                _print_json(_job_json(job))
            else:
                sys.stdout.write(job.id + "\n")
            return
        state.job_id = job.id
        sys.stderr.write(f"job {job.id} queued on {pc.base_url}\n")
        sys.stderr.flush()
        doc = _wait(pc, job, job.name or job.id[:8])
    if out is not None:
        try:
            out.write_text(json.dumps(doc, allow_nan=False) + "\n", encoding="utf-8")
        except OSError as exc:
            _fail(f"--out: cannot write {str(out)!r}: {exc.strerror or exc}")
    if as_json:
        _print_json(doc)
    else:
        _summary(doc, job.id)
    raise typer.Exit(EXIT_OK if doc.get("outcome") == "captured" else EXIT_FAILED)


@app.command()
def status(
    job_id: JobId,
    as_json: AsJson = False,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """A job's state: status, progress, times, error. Exit 0 (whatever the job's state), 2 for an unknown id."""
    pc = _connect(server, token, retries)
    with pc, _remote(pc):
        job = pc.get(job_id)
    if as_json:
        _print_json(_job_json(job))
        return
    state = job.status
    if job.status in ("queued", "running"):
        state += f" (iteration {_progress(job)})"
    elif job.status == "succeeded" and job.outcome:
        state += f" (outcome {job.outcome} after {job.progress.iteration} iterations)"
    rows = [("job", job.id), ("status", state), ("name", f"{job.name or '-'} (seed {job.seed})"),
            ("created", _when(job.created_at)), ("started", _when(job.started_at)), ("finished", _when(job.finished_at))]
    if job.attempts is not None and (job.attempts > 1 or job.status == "failed"):
        rows.append(("attempts", f"{job.attempts} of {job.max_attempts}"))
    if job.error:
        rows.append(("error", job.error))
    for key, value in rows:
        sys.stdout.write(f"{key:<9} {value}\n")


@app.command()
def result(
    job_id: JobId,
    wait: Annotated[bool, typer.Option("--wait", "-w", help="Wait for the job to end first (a progress bar on stderr when it is a terminal).")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Write the result document to this file instead of stdout.")] = None,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """Print a succeeded job's result document (JSON) on stdout.

    Exit 0 printed, 1 the job failed or was cancelled, 2 an unknown id or a job not finished yet."""
    if out is not None and not out.parent.is_dir():
        _fail(f"--out: directory {str(out.parent)!r} does not exist")
    from clients.errors import ConflictError

    pc = _connect(server, token, retries)
    with pc, _remote(pc) as state:
        state.job_id = job_id if wait else None
        if wait:
            doc = _wait(pc, pc.get(job_id), job_id[:8])
        else:
            try:
                doc = pc.result(job_id)
            except ConflictError as exc:
                job = pc.get(job_id)
                if job.status in ("failed", "cancelled"):
                    reason = f": {job.error}" if job.error else ""
                    _fail(f"job {job.id} {job.status}{reason}; it has no result", EXIT_FAILED)
                if job.status in ("queued", "running"):
                    _fail(f"job {job.id} is {job.status} ({_progress(job)}); the result exists once it has "
                          f"succeeded (`pathchase result --wait {job.id}` waits for it)")
                raise exc
    text = json.dumps(doc, allow_nan=False)
    if out is not None:
        try:
            out.write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            _fail(f"--out: cannot write {str(out)!r}: {exc.strerror or exc}")
        return
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


@app.command()
def cancel(
    job_id: JobId,
    as_json: AsJson = False,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """Cancel a queued or running job. Exit 0 cancelled, 2 an unknown id or a job that already ended otherwise."""
    pc = _connect(server, token, retries)
    with pc, _remote(pc):
        job = pc.cancel(job_id)
    if job.status != "cancelled":
        _fail(f"job {job.id} already {job.status}; not cancelled")
    if as_json:
        _print_json(_job_json(job))
    else:
        sys.stdout.write(f"job {job.id} {job.status}\n")


@app.command()
def delete(
    job_id: JobId,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """Remove a finished job and its result. Exit 0 removed, 2 an unknown id or a job still queued or running."""
    pc = _connect(server, token, retries)
    with pc, _remote(pc):
        pc.delete(job_id)
    sys.stdout.write(f"job {job_id} deleted\n")


@app.command()
def jobs(
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list of job records on stdout.")] = False,
    limit: Annotated[Optional[int], typer.Option("--limit", "-n", min=1, help="Show at most N jobs (default: all).")] = None,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """The service's jobs, newest first: a table, or a JSON list with --json."""
    pc = _connect(server, token, retries)
    with pc, _remote(pc):
        records = list(pc.jobs(limit=limit))
    if as_json:
        _print_json([_job_json(j) for j in records])
        return
    if not records:
        sys.stderr.write("no jobs\n")
        return
    head = ("ID", "STATUS", "OUTCOME", "ITERATION", "NAME", "SEED", "CREATED")
    rows = [(j.id, j.status, j.outcome or "-", _progress(j), _clip(j.name or "-", 24), str(j.seed), _when(j.created_at))
            for j in records]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        sys.stdout.write("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() + "\n")


def _clip(text: str, width: int) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 1] + "…"
