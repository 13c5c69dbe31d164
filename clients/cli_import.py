"""``pathchase scenarios --import FILE``: a user's map as a scenario document on stdout (docs/cli.md).

The reading and the geometry are :mod:`planner_core.suites.importers`'; this module parses the
options, reports bad input on one line with exit 2 and prints the validated document.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

from clients.cli_common import fail


def parse_xy(option: str, value: str | None) -> tuple[float, float] | None:
    """``X,Y`` as two finite numbers (None stays None); anything else is a usage error."""
    if value is None:
        return None
    parts = value.split(",")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        fail(f"{option}: expected X,Y (two numbers), got {value!r}")
    if not (math.isfinite(x) and math.isfinite(y)):
        fail(f"{option}: expected finite numbers, got {value!r}")
    return x, y


def import_command(
    file: Path,
    *,
    track: Path | None,
    target: str | None,
    goal: str | None,
    chaser: str | None,
    resolution: float | None,
    origin: str | None,
    target_step: float | None,
) -> None:
    """Import ``file``, validate the document and print it."""
    from planner_core.documents import parse_scenario
    from planner_core.errors import ScenarioError
    from planner_core.suites.importers import ImportProblem, import_map, read_track_csv

    points: list[tuple[float, float]] | None = None
    lines: list[int] = []
    if track is not None:
        try:
            text = track.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            fail(f"--track: cannot read {str(track)!r}: {getattr(exc, 'strerror', None) or exc}")
        try:
            points, lines = read_track_csv(text, track.name)
        except ImportProblem as exc:
            fail(f"--track: {exc}")
    start = parse_xy("--target", target)
    try:
        doc = import_map(file, target=start, goal=parse_xy("--goal", goal), chaser=parse_xy("--chaser", chaser),
                         track=points, resolution=resolution, origin=parse_xy("--origin", origin),
                         target_step=target_step,
                         track_start=f"--track {track.name} line {lines[0]}" if track is not None else "")
    except ImportProblem as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{file}: cannot read: {getattr(exc, 'strerror', None) or exc}")
    try:
        parse_scenario(doc)
    except ScenarioError as exc:
        message = str(exc)
        if track is not None:
            # target.track[i] is CSV row lines[i + skipped]: the first row is the start without --target
            skipped = 0 if start is not None else 1

            def line_of(m: re.Match[str]) -> str:
                i = int(m.group(1)) + skipped
                return f"{m.group(0)} ({track.name} line {lines[i]})" if i < len(lines) else m.group(0)

            message = re.sub(r"target\.track\[(\d+)\]", line_of, message)
        fail(message)
    sys.stdout.write(json.dumps(doc, indent=2) + "\n")
