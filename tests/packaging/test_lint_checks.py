"""``make lint`` (``scripts/lint.py`` with this project's ``pyproject.toml``) fails on each kind
of violation it is there for, and passes on a clean tree: shown on small trees made for it.
(``make test`` runs ``make lint`` on the real tree before the suite.)"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

CLEAN = {
    "planner_core/__init__.py": '"""The core."""\n',
    "planner_core/geometry/obstacles.py": '''\
        """Geometry."""

        from __future__ import annotations

        import math


        def norm(x: float, y: float) -> float:
            """The length of (x, y)."""
            return math.hypot(x, y)
        ''',
    "service/__init__.py": "",
    "service/app.py": '''\
        from planner_core.geometry.obstacles import norm


        def size(x, y):
            return norm(x, y)
        ''',
    "clients/__init__.py": "",
}


def lint(tmp_path: Path, changes: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """scripts/lint.py on a copy of this project's configuration and CLEAN + ``changes``."""
    root = tmp_path / "proj"
    (root / "scripts").mkdir(parents=True)
    shutil.copy(REPO / "pyproject.toml", root)
    for name in ("lint.py", "import_graph.py"):
        shutil.copy(REPO / "scripts" / name, root / "scripts")
    # this tree has none of the real tree's allow-listed circles
    graph = root / "scripts" / "import_graph.py"
    text = graph.read_text()
    start = text.index("KNOWN_CIRCLES: tuple[frozenset[str], ...] = (")
    end = text.index("\n)\n", start) + 3
    graph.write_text(text[:start] + "KNOWN_CIRCLES: tuple[frozenset[str], ...] = ()\n" + text[end:])
    for rel, source in {**CLEAN, **changes}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(textwrap.dedent(source))
    return subprocess.run([sys.executable, str(root / "scripts" / "lint.py")], cwd=root, capture_output=True, text=True,
                          timeout=300)


def test_a_clean_tree_passes(tmp_path: Path) -> None:
    r = lint(tmp_path, {})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "lint: ruff, mypy and the import graph: ok" in r.stdout


@pytest.mark.parametrize("rel, source, check, message", [
    # ruff: import sorting
    ("service/order.py", "import sys\nimport os\n\nprint(os, sys)\n", "ruff", "I001"),
    # ruff: pyflakes
    ("clients/unused.py", "import os\n", "ruff", "F401"),
    # ruff: docstrings, in planner_core only (the same file in service passes: see below)
    ("planner_core/nodoc.py", '"""A module."""\n\n\ndef public(x: int) -> int:\n    return x\n', "ruff", "D103"),
    # ruff: a noqa comment that suppresses nothing
    ("service/noqa.py", "X = 1  # " + "noqa: E501\n", "ruff", "RUF100"),
    # mypy strict on planner_core: an unannotated function
    ("planner_core/untyped.py", '"""A module."""\n\n\ndef f(x):\n    """Identity."""\n    return x\n', "mypy", "no-untyped-def"),
    # mypy on service: a wrong type
    ("service/wrong.py", "def f(x: int) -> str:\n    return x\n", "mypy", "return-value"),
    # mypy: an ignore without its error code
    ("clients/ignore.py", "X: int = 'a'  # type: ignore\n", "mypy", "ignore-without-code"),
    # the import graph: an upward import
    ("planner_core/up.py", '"""Up."""\n\nfrom service import app\n\n__all__ = ["app"]\n', "import graph", "planner_core.up -> service.app"),
])
def test_a_violation_fails(tmp_path: Path, rel: str, source: str, check: str, message: str) -> None:
    r = lint(tmp_path, {rel: source})
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"lint: failed: {check}\n" in r.stdout and message in r.stdout, r.stdout + r.stderr


def test_docstrings_and_strict_types_are_planner_core_only(tmp_path: Path) -> None:
    """service/app.py of CLEAN has neither docstrings nor annotations on size(): it passes."""
    r = lint(tmp_path, {"clients/plain.py": "def public(x):\n    return x\n"})
    assert r.returncode == 0, r.stdout + r.stderr
