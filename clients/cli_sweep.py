"""``pathchase sweep SPEC.json [--wait] [--json] [--csv FILE]`` (docs/sweeps.md): submit an experiment
to the service, follow it with a progress bar, print its rows or write its runs as CSV.

``--json`` and ``--csv`` need the finished sweep, so they imply ``--wait``. Exit codes: 0 the sweep
succeeded (or was queued, without ``--wait``); 1 it ended failed or cancelled; 2 bad input (the
server's 422 names the field, e.g. ``grid["planner.w9"]``); 3 the server could not be reached.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, fail, read_text
from clients.cli_remote import Retries, Server, Token, _connect, _remote

app = typer.Typer()  # merged into the pathchase app by clients.cli


def _cell(v: Any, digits: int = 3) -> str:
    from rich.markup import escape

    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return escape(str(v))  # a group's value is the user's: text, never terminal markup


def _ci(row: Any, name: str) -> str:
    mean, ci = getattr(row, f"mean_{name}", None), getattr(row, f"{name}_ci95", None)
    if mean is None:
        return "-"
    return f"{mean:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else f"{mean:.3f}"


def _print_rows(rows: list[Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    from clients.bench import information_note

    note = information_note([{"knowledge": r.group.get("knowledge", r.group.get("planner.knowledge")), "planner": r.group.get("planner") or r.planner}
                             for r in rows], scope="Rows of one scenario set")
    table = Table(title="sweep rows (means with 95 % bootstrap intervals)", title_justify="left", caption=note,
                  caption_justify="left")
    keys = list(dict.fromkeys(k for r in rows for k in r.group))
    for head in [*keys, "runs", "success", "coll.", "capture ratio", "path ratio"]:
        table.add_column(head, justify="left" if head in keys else "right")
    for r in rows:
        table.add_row(*[_cell(r.group.get(k)) for k in keys], str(r.runs), _cell(r.success_rate, 2), _cell(r.collisions),
                      _ci(r, "capture_ratio"), _ci(r, "path_ratio"))
    Console(width=None if sys.stdout.isatty() else 160).print(table)


@app.command("sweep")
def sweep(
    spec_file: Annotated[str, typer.Argument(metavar="SPEC.json", help="The sweep (docs/sweeps.md) as JSON ('-' reads stdin).", show_default=False)],
    wait: Annotated[bool, typer.Option("--wait", help="Wait for the sweep to finish (a progress bar on stderr), then print its rows.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the rows (docs/benchmarks.md#metrics per group) as a JSON list on stdout, nothing else (implies --wait).")] = False,
    csv: Annotated[Optional[Path], typer.Option("--csv", help="Write one line per run (CSV, with a header) to this file (implies --wait).")] = None,
    server: Server = None,
    token: Token = None,
    retries: Retries = 3,
) -> None:
    """Submit a sweep (scenarios × seeds × planners × knowledge × grid × variants) to the service."""
    text = read_text(spec_file)
    try:
        json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        fail(f"{spec_file}: not valid JSON: {exc}", EXIT_BAD_INPUT)
    if csv is not None and not csv.parent.is_dir():
        fail(f"--csv: directory {str(csv.parent)!r} does not exist")
    wait = wait or as_json or csv is not None
    pc = _connect(server, token, retries)
    with pc, _remote(pc):
        rec = pc.submit_sweep(text.encode("utf-8"))
        if not wait:
            sys.stdout.write(f"{rec.id} {rec.status}: {rec.runs} runs in {rec.batches} batches\n")
            raise typer.Exit(EXIT_OK)
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            with Progress(TextColumn(f"[bold]sweep {rec.name}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[failed]}"),
                          TimeElapsedColumn(), console=Console(stderr=True), transient=True) as bar:
                task = bar.add_task("runs", total=rec.runs, failed="")

                def advance(s: Any) -> None:
                    bar.update(task, completed=s.progress.done + s.progress.failed,
                               failed=f"{s.progress.failed} failed" if s.progress.failed else "")

                rec = pc.wait_sweep(rec.id, on_progress=advance)
        else:
            rec = pc.wait_sweep(rec.id)
        if csv is not None:
            try:
                csv.write_text(pc.sweep_runs_csv(rec.id), encoding="utf-8")
            except OSError as exc:
                fail(f"--csv: cannot write {str(csv)!r}: {exc.strerror or exc}")
        rows = pc.sweep_rows(rec.id)
        if as_json:
            sys.stdout.write(json.dumps([r.model_dump(mode="json") for r in rows], allow_nan=False) + "\n")
            sys.stdout.flush()
        else:
            _print_rows(rows)
            sys.stdout.write(f"sweep {rec.id} {rec.status}: {rec.progress.done} runs done, {rec.progress.failed} failed "
                             f"of {rec.runs}\n")
        if rec.status != "succeeded":
            sys.stderr.write(f"error: sweep {rec.id} {rec.status}: {rec.error or ''}\n")
            raise typer.Exit(EXIT_FAILED)
    raise typer.Exit(EXIT_OK)
