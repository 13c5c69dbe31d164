"""``pathchase bench`` (docs/cli.md): its own Typer app, merged into the ``pathchase`` app by :mod:`clients.cli`."""

from __future__ import annotations

import datetime as _dt
import json
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any, Optional


import typer


from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, fail, iteration_bar, read_text

app = typer.Typer()  # merged into the pathchase app by clients.cli
_fail = fail


def _note_left_out(usable: tuple[str, ...]) -> None:
    """On stderr: the planners found that "every planner" leaves out, and why (broken, or
    unable to run here), so a table without one is not a surprise."""
    from planner_core.planners.registry import planners as found

    out = [f"{name} ({entry.error or entry.unavailable})" for name, entry in found().items() if name not in usable]
    if out:
        typer.echo(f"note: not run, as they cannot be used here: {'; '.join(out)}", err=True)


@app.command()
def bench(
    suite: Annotated[str, typer.Option("--suite", help="paper | random | movingai | barn | scaling | patrol | track.")] = "random",
    planners: Annotated[Optional[str], typer.Option("--planners", help="Comma-separated planners (default: every planner found, see `pathchase planners`).")] = None,
    count: Annotated[Optional[int], typer.Option("--count", help="Cases: paper seeds (10), random cases (20), Moving AI problems per map (3), BARN worlds (5), scaling seeds (3).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the suite's cases.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print the rows (docs/benchmarks.md#metrics) as a JSON list on stdout, nothing else.")] = False,
    server: Annotated[Optional[str], typer.Option("--server", envvar="PATHCHASE_URL", help="Run through this pathchase service (its workers) instead of locally.")] = None,
    local: Annotated[bool, typer.Option("--local", help="Run here even when PATHCHASE_URL is set.")] = False,
    token: Annotated[Optional[str], typer.Option("--token", help="API token for --server (default: $PATHCHASE_API_TOKEN).", show_default=False)] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Local processes (ignored with --server).")] = 1,
    repeat: Annotated[int, typer.Option("--repeat", help="Local runs: time each run this many times, keep the fastest (the results are identical).")] = 1,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Write report.md, rows.json, runs.json and plots here.")] = None,
    knowledge: Annotated[Optional[str], typer.Option("--knowledge", help="Comma-separated planner.knowledge values, each planner run under each: sensors,map (default: sensors).")] = None,
    aim: Annotated[Optional[str], typer.Option("--aim", help="Comma-separated planner.aim values, each planner run under each: target,intercept (default: target).")] = None,
    data: Annotated[Optional[Path], typer.Option("--data", help="Benchmark data folder with movingai/ and barn/ (default: $PATHCHASE_BENCH_DATA, else the data shipped with pathchase).")] = None,
) -> None:
    """Run a suite with several planners side by side; print a table (or --json rows)."""
    from clients import bench as B

    known = B.planner_names()
    if planners is None:
        _note_left_out(known)
    names = [p.strip() for p in (planners or ",".join(known)).split(",") if p.strip()]
    unknown = [p for p in names if p not in known]
    if unknown or not names:
        _fail(f"--planners: {_why_not(unknown[0], known) if unknown else 'no planner named'}")
    values: dict[str, list[str]] = {}
    for option, given, allowed in (("--knowledge", knowledge, B.KNOWLEDGE), ("--aim", aim, B.AIMS)):
        vals = [v.strip() for v in (given or allowed[0]).split(",") if v.strip()]
        bad = [v for v in vals if v not in allowed]
        if bad or not vals:
            _fail(f"{option}: unknown value {bad[0] if bad else '(none)'!r}; expected some of {','.join(allowed)}")
        values[option] = list(dict.fromkeys(vals))
    base_names = names
    names = B.variants(base_names, values["--knowledge"], values["--aim"])
    from planner_core.documents.limits import LIMITS

    if not 0 <= seed <= LIMITS.seed:
        _fail(f"--seed: must be a whole number from 0 to {LIMITS.seed}, got {seed}")
    if jobs < 1:
        _fail("--jobs: must be at least 1")
    if repeat < 1:
        _fail("--repeat: must be at least 1")
    if out is not None and out.exists() and not out.is_dir():
        _fail(f"--out: {str(out)!r} is not a directory")
    try:
        cases = B.build_suite(suite, count, seed, data)
    except B.BenchError as exc:
        _fail(str(exc))

    if local:
        server = None
    total = len(cases) * len(names)
    t0 = time.perf_counter()
    progress, task = None, None
    if sys.stderr.isatty():
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        progress = Progress(TextColumn(f"[bold]bench {suite}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                            console=Console(stderr=True), transient=True)
        task = progress.add_task("runs", total=total)
        progress.start()

    def on_done(_: dict[str, Any]) -> None:
        if progress is not None:
            progress.advance(task)

    try:
        if server:
            def on_progress(finished: int, total: int) -> None:
                if progress is not None:
                    progress.update(task, completed=finished)

            records = B.run_remote(cases, names, server, token=token or os.environ.get("PATHCHASE_API_TOKEN"),
                                   on_progress=on_progress)
        else:
            records = B.run_local(cases, names, jobs=jobs, on_done=on_done, repeat=repeat)
    except B.BenchError as exc:
        _fail(str(exc))
    except B.ServerError as exc:
        _fail(str(exc), EXIT_UNREACHABLE)
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    finally:
        if progress is not None:
            progress.stop()
    wall = time.perf_counter() - t0
    rows = B.aggregate(records, names)
    if out is not None:
        meta = {
            "suite": suite,
            "command": "pathchase " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
            "machine": B.machine(),
            "date": _dt.date.today().isoformat(),
            "mode": f"server {server}" if server else f"local, --jobs {jobs}" + (f", fastest of {repeat}" if repeat > 1 else ""),
            "bench_wall_s": wall,
        }
        try:
            B.write_report(out, rows, records, meta)
        except OSError as exc:
            _fail(f"--out: cannot write {str(out)!r}: {exc.strerror or exc}")
    if as_json:
        sys.stdout.write(json.dumps(rows, allow_nan=False) + "\n")
        sys.stdout.flush()
    else:
        B.print_table(rows)
        sys.stdout.write(f"{len(records)} runs in {wall:.1f} s ({'server ' + server if server else f'{jobs} local process(es)'})\n")
    raise typer.Exit(EXIT_OK)


def _why_not(name: str, known: tuple[str, ...]) -> str:
    """Why ``name`` cannot be benched here: unknown, or found but broken or unavailable (the reason)."""
    from planner_core.errors import ScenarioError
    from planner_core.planners.registry import planners
    from planner_core.planners.registry import entry as planner_entry

    if name in planners():
        try:
            planner_entry(name)
        except ScenarioError as exc:
            return str(exc.errors[0]["message"])
    return f"unknown planner {name!r}; expected some of {','.join(known)}"


__all__ = ["bench", "EXIT_BAD_INPUT"]
