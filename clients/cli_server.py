"""``pathchase serve`` and ``pathchase worker`` (docs/cli.md), merged into the ``pathchase`` app by
:mod:`clients.cli`.

``service`` (FastAPI, RQ, the numerics) is imported inside the commands only, so the rest of
the CLI stays light.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Optional

import typer

from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED
from clients.cli_common import fail as _fail

app = typer.Typer()  # merged into the pathchase app by clients.cli


def _check_settings() -> None:
    """The service's ``PATHCHASE_*`` settings, read once here so that a bad value is bad usage
    (exit 2, one line naming the variable) rather than a traceback from inside the service."""
    from pydantic import ValidationError

    from service.settings import get_settings

    try:
        get_settings()
    except ValidationError as exc:
        problems = [f"PATHCHASE_{'_'.join(str(p) for p in e['loc'][:1]).upper()}: {e['msg']} (got {e.get('input')!r})"
                    for e in exc.errors(include_url=False)]
        _fail("; ".join(problems))


@app.command()
def serve(
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on.", min=0, max=65535)] = 8000,
    workers: Annotated[Optional[int], typer.Option("--workers", help="Worker processes here (default: the number of cores; 0 for an API-only replica).", min=0, max=1024, show_default=False)] = None,
    queue: Annotated[Optional[str], typer.Option("--queue", help="Redis URL of a distributed queue (redis://HOST:PORT/DB); default: an embedded Redis.", envvar="PATHCHASE_QUEUE_URL", show_default=False)] = None,
    data_dir: Annotated[Optional[Path], typer.Option("--data-dir", help="Where the embedded queue keeps its data (default: ~/.local/share/pathchase).", show_default=False)] = None,
) -> None:
    """The REST service with its workers, on an embedded queue unless --queue names a distributed one.

    Set PATHCHASE_API_TOKEN to require that token of every /v1 request (docs/operations.md)."""
    if queue is not None and not queue.startswith(("redis://", "rediss://", "unix://")):
        _fail("--queue: expected a redis://HOST:PORT/DB, rediss:// or unix:// URL")
    if queue is not None and data_dir is not None:
        _fail("--data-dir is for the embedded queue; it cannot be combined with --queue")
    _check_settings()
    from service.embedded import ServeError, serve as run_serve

    try:
        code = run_serve(host=host, port=port, workers=workers, queue_url=queue, data_dir=data_dir)
    except ServeError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        code = 0
    raise typer.Exit(code)


@app.command()
def worker(
    queue: Annotated[Optional[str], typer.Option("--queue", help="Redis URL of the queue (redis://HOST:PORT/DB).", envvar="PATHCHASE_QUEUE_URL", show_default=False)] = None,
    burst: Annotated[bool, typer.Option("--burst", help="Exit once the queue is empty.")] = False,
) -> None:
    """A worker process only, for multi-machine deployments."""
    if not queue:
        _fail("--queue is required (or PATHCHASE_QUEUE_URL)")
    if not queue.startswith(("redis://", "rediss://", "unix://")):
        _fail("--queue: expected a redis://HOST:PORT/DB, rediss:// or unix:// URL")
    _check_settings()
    import redis

    from service.worker import run_worker

    try:
        run_worker(queue, burst=burst)
    except (redis.ConnectionError, redis.TimeoutError) as exc:
        _fail(f"--queue: cannot reach {queue}: {exc}", 3)
    except KeyboardInterrupt:
        pass
    except Exception as exc:  # pragma: no cover
        if os.environ.get("PATHCHASE_DEBUG"):
            raise
        _fail(f"worker failed: {type(exc).__name__}: {exc}", EXIT_FAILED)
