"""The import graph: ``planner_core`` < ``service`` < ``clients`` (no module of a lower package
imports a higher one, lazily or not) and no import circle inside a package, checked on this tree
by ``scripts/import_graph.py``, whose own failures are shown on small trees made to fail."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import import_graph
import pytest

REPO = Path(__file__).resolve().parents[2]


def tree(root: Path, files: dict[str, str]) -> Path:
    """The three packages (empty ``__init__``) plus ``files`` (path -> source) under ``root``."""
    for package in import_graph.LAYERS:
        (root / package).mkdir(parents=True, exist_ok=True)
        (root / package / "__init__.py").write_text('"""A package."""\n')
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root


# ---------------------------------------------------------------------------- this tree


def test_this_tree_follows_the_rules() -> None:
    assert import_graph.check(REPO) == []


def test_the_graph_sees_the_known_edges() -> None:
    """The reader finds real edges of this tree (so an empty violation list means something)."""
    edges = import_graph.graph(REPO)
    assert "planner_core.documents" in edges["planner_core.simulation.loop"]  # top-level import
    assert "planner_core.simulation.loop" in edges["clients.cli"]  # inside `pathchase run`
    assert "service.embedded" in edges["clients.cli_server"]  # inside `pathchase serve`
    assert "service.routers.jobs" in edges["service.app"]  # inside create_app
    assert not any(t.startswith(("service", "clients")) for s, ts in edges.items() if s.startswith("planner_core") for t in ts)
    assert not any(t.startswith("clients") for s, ts in edges.items() if s.startswith("service") for t in ts)


def test_known_circles_are_still_circles() -> None:
    """Each allow-listed circle exists today (check() would also report one that is gone)."""
    present = import_graph.circles(import_graph.graph(REPO))
    assert set(import_graph.KNOWN_CIRCLES) <= set(present)


# ---------------------------------------------------------------------------- the checker fails


@pytest.mark.parametrize("rel, source, edge", [
    ("planner_core/low.py", "from service import app\n", "planner_core.low -> service.app"),
    ("planner_core/low.py", "def f():\n    import clients.cli\n", "planner_core.low -> clients.cli"),
    ("planner_core/low.py", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from service.app import X\n",
     "planner_core.low -> service.app"),
    ("service/mid.py", "def f():\n    from clients import cli\n", "service.mid -> clients.cli"),
    ("service/sub/deep.py", "from ...clients import cli\n", "service.sub.deep -> clients.cli"),
])
def test_an_upward_import_fails(tmp_path: Path, rel: str, source: str, edge: str) -> None:
    root = tree(tmp_path, {rel: source, "service/app.py": "", "clients/cli.py": "", "service/sub/__init__.py": ""})
    problems = import_graph.check(root, known_circles=())
    assert len(problems) == 1 and problems[0].startswith(edge), problems


def test_downward_imports_pass(tmp_path: Path) -> None:
    root = tree(tmp_path, {
        "planner_core/a.py": "import math\nfrom planner_core import b\n",
        "planner_core/b.py": "import numpy\n",
        "service/app.py": "from planner_core.a import x\nfrom . import store\n",
        "service/store.py": "import planner_core.b\n",
        "clients/cli.py": "def run():\n    from service.app import create_app\n    from planner_core import a\n",
    })
    assert import_graph.check(root, known_circles=()) == []


@pytest.mark.parametrize("files, circle", [
    ({"planner_core/a.py": "from planner_core import b\n", "planner_core/b.py": "def f():\n    from planner_core.a import g\n"},
     "planner_core.a <-> planner_core.b"),
    ({"service/a.py": "from . import b\n", "service/b.py": "from .c import x\n", "service/c.py": "import service.a\n"},
     "service.a <-> service.b <-> service.c"),
    ({"clients/__init__.py": "from clients.x import y\n", "clients/x.py": "from clients import z\n"},
     "clients <-> clients.x"),
])
def test_an_import_circle_fails(tmp_path: Path, files: dict[str, str], circle: str) -> None:
    root = tree(tmp_path, files)
    assert import_graph.check(root, known_circles=()) == [f"import circle: {circle}"]


def test_only_the_exact_known_circle_is_allowed(tmp_path: Path) -> None:
    root = tree(tmp_path, {"service/a.py": "from . import b\n", "service/b.py": "from . import a\n"})
    assert import_graph.check(root, known_circles=[frozenset({"service.a", "service.b"})]) == []
    # the circle grows: no longer the allowed one
    (root / "service" / "c.py").write_text("from . import a\n")
    (root / "service" / "b.py").write_text("from . import c\n")
    problems = import_graph.check(root, known_circles=[frozenset({"service.a", "service.b"})])
    assert "import circle: service.a <-> service.b <-> service.c" in problems
    # an allowed circle that was untied must leave the list
    (root / "service" / "a.py").write_text("")
    (root / "service" / "b.py").write_text("")
    assert import_graph.check(root, known_circles=[frozenset({"service.a", "service.b"})]) == [
        "known circle is gone, remove it from KNOWN_CIRCLES: service.a, service.b"]


def test_the_script_exits_1_on_a_violation(tmp_path: Path) -> None:
    script = REPO / "scripts" / "import_graph.py"
    good = tree(tmp_path / "good", {"service/app.py": "import planner_core\n"})
    bad = tree(tmp_path / "bad", {"planner_core/x.py": "import service\n"})
    r = subprocess.run([sys.executable, str(script), str(bad)], capture_output=True, text=True)
    assert r.returncode == 1 and "planner_core.x -> service" in r.stdout
    # the real KNOWN_CIRCLES are not in these trees: a listed circle that is gone is an error
    r = subprocess.run([sys.executable, str(script), str(good)], capture_output=True, text=True)
    assert r.returncode == (1 if import_graph.KNOWN_CIRCLES else 0), r.stdout
    r = subprocess.run([sys.executable, str(script), str(REPO)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout


# ---------------------------------------------------------------------------- import clients


HEAVY = ("numpy", "shapely", "numba", "matplotlib", "PIL", "planner_core", "service", "fastapi", "uvicorn", "rq", "redis",
         "starlette")


def test_the_whole_cli_help_stays_light() -> None:
    """``import clients``, ``clients.cli`` with every command registered, and the help of
    every command load none of the numerics, the service and its server stack (pydantic and
    httpx may load: the remote commands use them)."""
    code = textwrap.dedent(f"""
        import sys
        import clients, clients.cli
        from typer.main import get_command
        from typer.testing import CliRunner
        names = sorted(get_command(clients.cli.app).commands)
        assert {{"run", "scenarios", "serve", "worker", "submit", "render", "bench"}} <= set(names), names
        runner = CliRunner()
        for args in [["--help"]] + [[n, "--help"] for n in names]:
            r = runner.invoke(clients.cli.app, args)
            assert r.exit_code == 0, (args, r.output)
        heavy = [m for m in {HEAVY!r} if m in sys.modules]
        assert not heavy, heavy
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
