"""The documentation site builds with ``mkdocs build --strict`` (a broken link, anchor, page or
directive fails it), and what it generates matches the code: a page per built-in planner, every
planner setting, every CLI command, every REST operation."""

from __future__ import annotations

import html
import json
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MKDOCS = Path(sys.executable).parent / "mkdocs"

# one worker builds the site once for the module (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("docs-site")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run([str(MKDOCS), "build", "--strict", "--site-dir", str(out)], cwd=REPO, capture_output=True, text=True,
                       timeout=600, env={"NO_MKDOCS_2_WARNING": "1", "PATH": f"{MKDOCS.parent}:/usr/bin:/bin"})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-5000:]
    assert not re.search(r"^(WARNING|ERROR)", r.stderr, flags=re.M), r.stderr[-5000:]
    return out


def text_of(page: Path) -> str:
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8"))).split())


def test_a_page_per_built_in_planner(site: Path) -> None:
    from planner_core.documents import PlannerSettings

    names = typing.get_args(PlannerSettings.model_fields["algorithm"].annotation)
    aliases = {"predictive-step"}  # read as "predictive"
    for name in set(names) - aliases:
        page = site / "planners" / f"{name}.html"
        assert page.is_file(), name
        assert f'"algorithm": "{name}"' in text_of(page), name


def test_the_settings_tables_are_the_models(site: Path) -> None:
    from planner_core.documents import PlannerSettings

    page = text_of(site / "scenario.html")
    for name, field in PlannerSettings.model_fields.items():
        assert f" {name} " in page, name
        # compared without white space: a Markdown code span renders as an element of its own
        assert "".join((field.description or "").replace("`", "").split())[:40] in "".join(page.split()), name
    from planner_core.documents import LIMITS

    for name, value in LIMITS.as_dict().items():
        assert f" {name} {value:g} " in page if isinstance(value, float) else f" {name} {value} " in page, name
    w1 = re.search(r"w1\s+float\s+0\.5\s+\[0, 1\]", text_of(site / "planners" / "pso-ba.html"))
    assert w1, "pso-ba's table row of w1: type, default and bounds"


def test_the_cli_page_names_every_command(site: Path) -> None:
    import typer.main

    from clients.cli import app

    page = text_of(site / "cli.html")
    for name, cmd in typer.main.get_command(app).commands.items():  # type: ignore[attr-defined]
        assert f"pathchase {name}" in page, name
        for p in cmd.params:
            if p.param_type_name == "option" and not p.hidden:
                assert p.opts[0] in page, (name, p.opts)


def test_the_rest_page_is_the_openapi_document(site: Path) -> None:
    from service.app import create_app

    doc = create_app().openapi()
    assert json.loads((site / "openapi.json").read_text()) == json.loads(json.dumps(doc))
    page = text_of(site / "rest-api.html")
    for path, ops in doc["paths"].items():
        for method in ops:
            assert f"{method.upper()} {path}" in page, (method, path)


def test_the_api_reference_is_generated(site: Path) -> None:
    page = text_of(site / "reference.html")
    for name in ("planner_core.run", "planner_core.parse_scenario", "planner_core.Result", "planner_core.Scenario"):
        assert name in page, name
    client = text_of(site / "client.html")
    assert "submit_sweep" in client and "AsyncPathchaseClient" in client


def test_the_site_works_offline(site: Path) -> None:
    """No font, script or style from another host (material's web fonts are off)."""
    for page in site.rglob("*.html"):
        text = page.read_text(encoding="utf-8")
        remote = re.findall(r'<(?:script|link)[^>]+(?:src|href)="(https?://[^"]+)"', text)
        assert not remote, (page.name, remote)
