"""``pathchase planners``: every planner found (built-in or a plugin), and the contract check."""

from __future__ import annotations

import json
import sys
from typing import Annotated, Any

import typer

from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, fail

app = typer.Typer()
_BOUNDS = (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<"))


def _text(cat: dict[str, Any]) -> str:
    lines = []
    for p in cat["planners"]:
        head = f"{p['name']}  ({p['distribution']} {p['version']})"
        if p["error"]:
            lines.append(f"{head}  BROKEN: {p['error']}")
            continue
        lines.append(f"{head}  {p['summary']}")
        for name, s in p["settings"].items():
            bounds = ", ".join(f"{op} {s[k]}" for k, op in _BOUNDS if k in s)
            lines.append(f"    {name} = {json.dumps(s.get('default'))}{'  [' + bounds + ']' if bounds else ''}  {s.get('description', '')}")
    lines.append("common settings of every planner: " + ", ".join(f"{k} = {json.dumps(v.get('default'))}"
                                                                for k, v in cat["common_settings"].items()))
    return "\n".join(lines) + "\n"


@app.command("planners")
def planners(
    as_json: Annotated[bool, typer.Option("--json", help="Print the list as JSON (what GET /v1/planners answers).")] = False,
    check: Annotated[str | None, typer.Option("--check", metavar="NAME", help="Run the planner contract on NAME (planner_core.testing.check_planner).")] = None,
) -> None:
    """Every planner in the 'pathchase.planners' entry points (built-in and plugins), or --check NAME."""
    from planner_core.errors import ScenarioError
    from planner_core.planners.registry import catalogue

    if check is not None:
        from planner_core.testing import check_planner

        try:
            report = check_planner(check, raise_on_failure=False)
        except ScenarioError as exc:
            fail(f"--check: {exc}", EXIT_BAD_INPUT)
        for line in report.lines():
            sys.stdout.write(f"{check}: {line}\n")
        if not report.ok:
            raise typer.Exit(EXIT_FAILED)
        return
    cat = catalogue()
    sys.stdout.write(json.dumps(cat, indent=2) + "\n" if as_json else _text(cat))
