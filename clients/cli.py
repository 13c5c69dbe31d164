"""The ``pathchase`` command line (docs/cli.md).

Commands stay thin: they read input, call the library, and print. ``planner_core`` (numpy,
shapely, numba) is imported inside the commands that run locally, so that the remote commands
living here later start fast and work without the numerics installed.

Exit codes: 0 success (captured), 1 the run failed (``timeout`` or ``failed``), 2 bad input or
usage (one line on stderr naming the field, no traceback), 3 server unreachable (remote commands).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn, Optional

import typer

if TYPE_CHECKING:
    from planner_core.documents import Result, Scenario

from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, fail, iteration_bar, read_text

app = typer.Typer(
    name="pathchase",
    help="Moving-target path planning: the paper's PSO-BA + LS + ODA chase.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


# the names the local commands use (kept: scripts and notebooks may have imported them)
_fail = fail
_read_text = read_text


def _load_scenario(file: Optional[str], name: Optional[str], seed: Optional[int]) -> Scenario:
    from planner_core import scenarios
    from planner_core.errors import ScenarioError
    from planner_core import parse_scenario
    from planner_core.documents import load_document

    if (file is None) == (name is None):
        _fail("give either a scenario FILE or --scenario NAME (see `pathchase scenarios`)")
    try:
        doc: Any = scenarios.get(name) if name is not None else load_document(_read_text(file or "-"))
        if seed is not None and isinstance(doc, dict):
            doc["seed"] = seed  # validated with the rest of the document
        return parse_scenario(doc)
    except ScenarioError as exc:
        _fail(str(exc))


def _run_with_progress(scenario: Scenario) -> Result:
    from planner_core.simulation.loop import run as simulate

    if not sys.stderr.isatty():
        return simulate(scenario)
    with iteration_bar(scenario.name, scenario.max_iterations) as advance:
        return simulate(scenario, callback=lambda p: advance(p.iteration, p.max_iterations))


def _summary(result: Result) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    colour = {"captured": "green", "timeout": "yellow", "failed": "red"}[result.outcome]
    head = f"[bold {colour}]{result.outcome}[/] after {result.iterations} iterations"
    if result.capture_iteration is not None:
        head += f" (capture at iteration {result.capture_iteration})"
    # the scenario's name and the error are the user's and a planner's words: never markup
    console.print(f"{escape(result.scenario.name)}: {head} in {result.elapsed_s:.3f} s")
    table = Table(box=None, pad_edge=False)
    for col in ("robot", "path length", "smoothness (deg)", "min clearance", "collisions"):
        table.add_column(col, justify="left" if col == "robot" else "right")
    for robot in ("chaser", "target"):
        m = result.metrics[robot]
        clearance = "-" if m.min_clearance is None else f"{m.min_clearance:.3f}"
        table.add_row(robot, f"{m.path_length:.2f}", f"{m.smoothness_deg:.1f}", clearance, str(m.collisions))
    console.print(table)
    if result.error:
        console.print(f"[red]reason:[/] {escape(result.error)}")


@app.command()
def run(
    file: Annotated[Optional[str], typer.Argument(metavar="FILE", help="Scenario JSON file ('-' reads stdin).", show_default=False)] = None,
    scenario: Annotated[Optional[str], typer.Option("--scenario", "-s", help="Run a built-in scenario instead of FILE.")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Override the scenario's seed.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result document on stdout, nothing else.")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Also write the result document to this file.")] = None,
) -> None:
    """Run one scenario here (no server). Exit 0 if captured, 1 on timeout or failure, 2 on bad input."""
    sc = _load_scenario(file, scenario, seed)
    if out is not None and not out.parent.is_dir():
        _fail(f"--out: directory {str(out.parent)!r} does not exist")

    from planner_core.errors import PathchaseError, ScenarioError

    try:
        result = _run_with_progress(sc)
    except ScenarioError as exc:
        _fail(str(exc))
    except PathchaseError as exc:
        _fail(f"run failed: {exc}", EXIT_FAILED)
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    except Exception as exc:
        if os.environ.get("PATHCHASE_DEBUG"):
            raise
        _fail(f"internal error: {type(exc).__name__}: {exc} (set PATHCHASE_DEBUG=1 for a traceback)", EXIT_FAILED)

    text = json.dumps(result.model_dump(mode="json"), allow_nan=False)
    if out is not None:
        try:
            out.write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            _fail(f"--out: cannot write {str(out)!r}: {exc.strerror or exc}")
    if as_json:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    else:
        _summary(result)
    raise typer.Exit(EXIT_OK if result.outcome == "captured" else EXIT_FAILED)


@app.command("scenarios")
def list_scenarios(
    show: Annotated[Optional[str], typer.Option("--show", help="Print this scenario's JSON document.")] = None,
    generate: Annotated[Optional[str], typer.Option("--generate", metavar="FAMILY", help="Generate cases of a family: open, trap, busy, maze, patrol or track (with --out).")] = None,
    count: Annotated[Optional[int], typer.Option("--count", help="With --generate: how many cases (default 10).", show_default=False)] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="With --generate: the seed (default 0; case i depends only on family, seed and i).", show_default=False)] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="With --generate: directory for one JSON file per case (created).")] = None,
    import_file: Annotated[Optional[Path], typer.Option("--import", metavar="FILE", help="A scenario (JSON on stdout) from a map: ROS map_server YAML, PNG/PGM occupancy image, Moving AI .map or BARN .world.")] = None,
    track: Annotated[Optional[Path], typer.Option("--track", metavar="CSV", help="With --import: target.track from x,y rows (header optional).")] = None,
    target: Annotated[Optional[str], typer.Option("--target", metavar="X,Y", help="With --import: the target's start.")] = None,
    goal: Annotated[Optional[str], typer.Option("--goal", metavar="X,Y", help="With --import: the target's goal.")] = None,
    chaser: Annotated[Optional[str], typer.Option("--chaser", metavar="X,Y", help="With --import: the chaser's start.")] = None,
    resolution: Annotated[Optional[float], typer.Option("--resolution", help="With --import of a bare PNG/PGM: length per pixel (default 1).")] = None,
    origin: Annotated[Optional[str], typer.Option("--origin", metavar="X,Y", help="With --import of a bare PNG/PGM: the image's lower-left corner (default 0,0).")] = None,
    target_step: Annotated[Optional[float], typer.Option("--target-step", help="With --import: the target's step (the chaser's is 1.5 x).")] = None,
) -> None:
    """The built-in scenarios (list, --show), generated ones (--generate) or your own map (--import)."""
    from planner_core import scenarios
    from planner_core.errors import ScenarioError

    chosen = [name for name, v in (("--show", show), ("--generate", generate), ("--import", import_file)) if v is not None]
    if len(chosen) > 1:
        _fail(f"{' and '.join(chosen)}: one at a time (each prints its own scenarios)")
    if generate is None and (count is not None or seed is not None or out is not None):
        _fail("--count, --seed and --out go with --generate FAMILY")  # else they would be lost
    if import_file is not None:
        from clients.cli_import import import_command

        import_command(import_file, track=track, target=target, goal=goal, chaser=chaser,
                       resolution=resolution, origin=origin, target_step=target_step)
        return
    if any(v is not None for v in (track, target, goal, chaser, resolution, origin, target_step)):
        _fail("--track, --target, --goal, --chaser, --resolution, --origin and --target-step go with --import FILE")

    if generate is not None:
        from planner_core.suites.generators import FAMILIES, generate as make_cases

        if generate not in FAMILIES:
            _fail(f"--generate: unknown family {generate!r}; expected one of {', '.join(FAMILIES)}")
        if out is None:
            _fail("--generate needs --out DIR")
        count = 10 if count is None else count
        seed = 0 if seed is None else seed
        if count < 1:
            _fail("--count: must be at least 1")
        if seed < 0:
            _fail(f"--seed: must be a whole number from 0, got {seed}")
        try:
            out.mkdir(parents=True, exist_ok=True)
            for doc in make_cases(generate, count, seed):
                path = out / f"{doc['name']}.json"
                path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
                sys.stdout.write(f"{path}\n")
        except OSError as exc:
            _fail(f"--out: cannot write {str(out)!r}: {exc.strerror or exc}")
        return
    if show is not None:
        try:
            doc = scenarios.get(show)
        except ScenarioError as exc:
            _fail(str(exc))
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return
    width = max(len(n) for n in scenarios.names())
    for name in scenarios.names():
        sys.stdout.write(f"{name:<{width}}  {scenarios.describe(name)}\n")


def main() -> None:
    """Console-script entry point ``pathchase``."""
    app()


# Every other command lives in its own module with its own Typer app, merged here (one place;
# none of those modules imports this one).
from clients import cli_bench, cli_planners, cli_remote, cli_render, cli_server, cli_sweep  # noqa: E402

for _commands in (cli_render.app, cli_remote.app, cli_bench.app, cli_sweep.app, cli_server.app, cli_planners.app):
    app.add_typer(_commands)

if __name__ == "__main__":
    main()
