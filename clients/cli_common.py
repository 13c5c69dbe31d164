"""What every ``pathchase`` command module shares: the exit codes, the one-line failure, reading
a file or stdin, and the iteration progress bar. The command modules (``cli.py``,
``cli_remote.py``, ``cli_render.py``, ``cli_bench.py``, ``cli_sweep.py``, ``cli_server.py``)
import this module only, never each other: ``cli.py`` gathers their Typer apps in one place.

Exit codes: 0 success, 1 the run or job failed, 2 bad input or usage, 3 the server could not be
reached or refused the request (docs/cli.md).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

import typer

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_UNREACHABLE = 3


def fail(message: str, code: int = EXIT_BAD_INPUT) -> NoReturn:
    """One line on stderr, then exit: scripts parse it, users read it."""
    sys.stderr.write(f"error: {' '.join(message.split())}\n")
    sys.stderr.flush()
    raise typer.Exit(code)


def read_text(file: str) -> str:
    """The text of ``file`` (``-``: stdin); a file that cannot be read is a usage error."""
    if file == "-":
        try:
            return sys.stdin.read()
        except (OSError, UnicodeDecodeError) as exc:
            fail(f"-: cannot read stdin: {exc}")
    try:
        return Path(file).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        fail(f"{file}: cannot read: {getattr(exc, 'strerror', None) or exc}")


@contextmanager
def iteration_bar(label: str, total: int) -> Iterator[Callable[[int, int | None], None]]:
    """A rich progress bar on stderr (transient); yields ``advance(done, total)``."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=total)
        yield lambda done, new_total=None: bar.update(task, completed=done, total=new_total or total)
