"""Every code block of ``README.md`` and ``docs/**/*.md`` that a user would paste runs here.

A fence's info string says what it is (see docs/contributing.md, "Code blocks are tests"):

- ``python``: run in order with the page's earlier python blocks (one namespace per page), in a
  temporary directory;
- ``sh`` / ``bash``: run by ``bash -euo pipefail`` in that directory, the installed
  ``pathchase`` first on ``PATH``;
- ``json``: parsed and validated against the schema its class names, ``{.scenario}``,
  ``{.result}`` or ``{.sweep}``;
- ``{.service}``: run against a live ``pathchase serve`` (its URL replaces the default
  ``http://127.0.0.1:8000`` and is ``PATHCHASE_URL``);
- ``{.skip}``: shown, not run;
- ``text``, ``toml``, ``yaml``, ``console``, ``dockerfile``: shown, not run (nothing to paste and run).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
DEFAULT_URL = "http://127.0.0.1:8000"
RUN = {"python", "sh", "bash", "json"}
SHOWN = {"text", "toml", "yaml", "console", "dockerfile", ""}
SCHEMAS = {"scenario", "result", "sweep"}
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<info>[^`]*)$")

sys.path.insert(0, str(REPO / "tests" / "service"))
from svc_helpers import Server  # noqa: E402


@dataclass(frozen=True)
class Block:
    page: str
    line: int
    lang: str
    classes: frozenset[str]
    code: str

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def parse_info(info: str) -> tuple[str, frozenset[str]]:
    """``sh {.service .x}`` → ("sh", {"service", "x"})."""
    info = info.strip()
    lang, _, rest = info.partition(" ")
    if lang.startswith("{"):
        lang, rest = "", info
    classes = frozenset(c[1:] for c in re.findall(r"\.[\w-]+", rest))
    return lang.lower(), classes


def blocks_of(path: Path) -> list[Block]:
    out: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    page = str(path.relative_to(REPO))
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, (lang, classes) = m.group("indent"), parse_info(m.group("info"))
        start, body = i + 1, []
        i += 1
        while i < len(lines) and lines[i].strip() != "```":
            body.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError(f"{page}:{start}: the code block is not closed")
        out.append(Block(page, start, lang, classes, "\n".join(body) + "\n"))
        i += 1
    return out


def pages() -> list[Path]:
    return [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


ALL = [b for p in pages() for b in blocks_of(p)]
RUNNABLE = [b for b in ALL if b.lang in RUN and "skip" not in b.classes]


def test_every_block_says_what_it_is() -> None:
    unknown = [f"{b.where} ({b.lang!r})" for b in ALL if b.lang not in RUN | SHOWN]
    assert not unknown, f"code blocks in a language the collector neither runs nor knows to show: {unknown}"
    untyped = [b.where for b in ALL if b.lang == "json" and "skip" not in b.classes and not b.classes & SCHEMAS]
    assert not untyped, f"json blocks must name their schema ({{.scenario}}, {{.result}}, {{.sweep}}) or be {{.skip}}: {untyped}"


def test_few_blocks_are_skipped() -> None:
    shown = [b for b in ALL if b.lang in RUN]
    skipped = [b for b in shown if "skip" in b.classes]
    print(f"\ncode blocks: {len(ALL)} in all, {len(RUNNABLE)} run, {len(skipped)} skipped, "
          f"{len(ALL) - len(shown)} shown only (text, toml, ...)")
    assert len(RUNNABLE) >= 25, len(RUNNABLE)  # a floor: a collector that finds nothing must fail
    assert len(skipped) < len(RUNNABLE), [b.where for b in skipped]


# -------------------------------------------------------------------------------- running
@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    srv = Server(tmp_path_factory.mktemp("docs-serve"), "--workers", "1", "--data-dir",
                 str(tmp_path_factory.mktemp("docs-data")))
    srv.start(timeout=300)  # the worker registers after its kernels are compiled: slow on a loaded machine
    try:
        yield srv.url
    finally:
        srv.stop()


def validate_json(block: Block) -> None:
    doc = json.loads(block.code)
    if "scenario" in block.classes:
        from planner_core import parse_scenario

        parse_scenario(doc)
    if "result" in block.classes:
        from planner_core import Result

        Result.model_validate(doc)
    if "sweep" in block.classes:
        from service.sweeps import SweepSpec

        SweepSpec.model_validate(doc)


def run_python(block: Block, ns: dict[str, Any], url: str | None) -> None:
    code = block.code.replace(DEFAULT_URL, url) if url else block.code
    exec(compile(code, block.where, "exec"), ns)  # the documentation's own examples, by design


def run_shell(block: Block, cwd: Path, env: dict[str, str], url: str | None) -> None:
    code = block.code.replace(DEFAULT_URL, url) if url else block.code
    if url:
        code = code.replace("localhost:8000", url.removeprefix("http://"))
    r = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, timeout=1200)
    assert r.returncode == 0, f"{block.where}: exit {r.returncode}\n--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}"


PAGES = sorted({b.page for b in RUNNABLE})


@pytest.mark.parametrize("page", PAGES)
def test_the_page_code_runs(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest) -> None:
    blocks = [b for b in RUNNABLE if b.page == page]
    url = request.getfixturevalue("live_server") if any("service" in b.classes for b in blocks) else None
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PATHCHASE_", "VIRTUAL_ENV"))}
    env.update(PATH=f"{BIN}{os.pathsep}{env.get('PATH', '')}", HOME=str(tmp_path), MPLBACKEND="Agg")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    for k in [k for k in os.environ if k.startswith("PATHCHASE_")]:
        monkeypatch.delenv(k)
    ns: dict[str, Any] = {"__name__": f"docs:{page}"}
    for block in blocks:
        service_url = url if "service" in block.classes else None
        block_env = dict(env, **({"PATHCHASE_URL": service_url} if service_url else {}))
        if service_url:
            monkeypatch.setenv("PATHCHASE_URL", service_url)
        else:
            monkeypatch.delenv("PATHCHASE_URL", raising=False)
        if block.lang == "json":
            validate_json(block)
        elif block.lang == "python":
            run_python(block, ns, service_url)
        else:
            run_shell(block, tmp_path, block_env, service_url)
