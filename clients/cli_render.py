"""``pathchase render RESULT.json -o OUT``: pictures of a result document (docs/cli.md).

Registered on :data:`clients.cli.app` when ``clients.cli`` is imported. Every check on the input
and options runs before matplotlib is imported, so bad input fails fast with one line on stderr
and exit code 2.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer


from clients.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, fail, iteration_bar, read_text

app = typer.Typer()  # merged into the pathchase app by clients.cli
_fail = fail
_read_text = read_text


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


@app.command("render")
def render_command(
    result_file: Annotated[str, typer.Argument(metavar="RESULT.json", help="A result document (`pathchase run --json`, `pathchase result ID`); '-' reads stdin.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="The picture; its suffix picks the format: .png, .svg, .gif, .mp4 (needs ffmpeg) or .html.", show_default=False)],
    iteration: Annotated[Optional[int], typer.Option("--iteration", "-k", help="Draw the state at this iteration (default the last); for .gif/.mp4 the last frame, for .html where the replay starts.")] = None,
    panels: Annotated[Optional[int], typer.Option("--panels", "-n", help="PNG/SVG: N snapshots at evenly spaced iterations in one image (6 for the paper's Figure 15).")] = None,
    duration: Annotated[Optional[float], typer.Option("--duration", "-d", help="GIF/MP4: one loop's length in seconds; HTML: how long a full replay takes.")] = None,
    fps: Annotated[Optional[float], typer.Option("--fps", help="GIF/MP4: frames per second instead of a fixed duration.")] = None,
) -> None:
    """Draw a result: a still (.png/.svg), an animation (.gif/.mp4) or a replay page (.html)."""
    from clients import render as pictures

    text = _read_text(result_file)
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except (json.JSONDecodeError, ValueError, RecursionError) as exc:
        _fail(f"{result_file}: not valid JSON: {exc}")
    if not out.parent.is_dir():
        _fail(f"-o: directory {str(out.parent)!r} does not exist")
    try:
        # render checks everything before it imports matplotlib: bad input fails fast
        pictures.render(doc, out, iteration=iteration, panels=panels, duration_s=duration, fps=fps)
    except pictures.RenderError as exc:
        message = str(exc)
        # Problems with the document name the file; the others name an option already.
        _fail(f"{result_file}: {message}" if message.startswith(("result document", "this is a scenario")) else message, EXIT_BAD_INPUT)
    except OSError as exc:
        _fail(f"-o: cannot write {str(out)!r}: {exc.strerror or exc}", EXIT_BAD_INPUT)
    except Exception as exc:
        if os.environ.get("PATHCHASE_DEBUG"):
            raise
        _fail(f"internal error: {type(exc).__name__}: {exc} (set PATHCHASE_DEBUG=1 for a traceback)", EXIT_FAILED)
    typer.echo(f"wrote {out}", err=True)
