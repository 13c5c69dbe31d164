"""``make lint`` (part of ``make test``): the static checks, configured in ``pyproject.toml``.

1. ``ruff check``: pycodestyle, pyflakes, import sorting, bugbear, pyupgrade, unused or blanket
   ``# noqa``; docstrings (pydocstyle) in ``planner_core``.
2. ``mypy``: strict on ``planner_core``, checked on ``service`` and ``clients``.
3. the import graph (``scripts/import_graph.py``): ``planner_core`` < ``service`` < ``clients``
   and no import circle in a package.

Run with the project's venv (``.venv/bin/python scripts/lint.py``), in the project's root or in
the root given as the one argument. Every check runs; the exit code is 1 if any failed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import import_graph  # noqa: E402  (a sibling script, found through the path set just above)


def main(argv: list[str]) -> int:
    root = Path(argv[1]).resolve() if len(argv) > 1 else HERE.parent
    failed = []
    for name, cmd in [
        ("ruff", [sys.executable, "-m", "ruff", "check", "--no-cache", "."]),
        ("mypy", [sys.executable, "-m", "mypy"]),
    ]:
        print(f"lint: {name}", flush=True)
        if subprocess.run(cmd, cwd=root).returncode != 0:
            failed.append(name)
    print("lint: import graph", flush=True)
    problems = import_graph.check(root)
    for line in problems:
        print(f"import-graph: {line}")
    if problems:
        failed.append("import graph")
    print(f"lint: failed: {', '.join(failed)}" if failed else "lint: ruff, mypy and the import graph: ok", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
