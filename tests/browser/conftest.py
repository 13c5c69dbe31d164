"""Fixtures of the viewer's end-to-end tests: Debian's Chromium driven by Playwright against a live
``pathchase serve`` (embedded Redis in a tmp data dir, one worker) on loopback.

The browser is ``/usr/bin/chromium`` (``apt-get install chromium``; ``make test`` installs it: ``scripts/system-deps.sh``), or
``PATHCHASE_CHROMIUM``. Playwright only drives it: ``playwright install`` (a download of its own
browser) is never run. Without Chromium or Playwright the browser tests fail in CI (``CI`` set)
and are skipped elsewhere, with the reason.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "service"))
from svc_helpers import Server  # noqa: E402
from viewer_helpers import TOKEN, Page  # noqa: E402

CHROMIUM = os.environ.get("PATHCHASE_CHROMIUM", "/usr/bin/chromium")
# The flags this machine's Chromium needs headless as root, offline (machine doc, "Known to work").
# Playwright adds --headless and its own fresh --user-data-dir.
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 800}


def _unavailable(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI: the browser tests must run; make test installs Debian's chromium: scripts/system-deps.sh)", pytrace=False)
    pytest.skip(reason)


# Module scope, not session: while Playwright's sync API is started, its event loop counts as
# running in this thread, and asyncio.run() in the other tests of the same (xdist) process fails.
# pytest tears module fixtures down as soon as the next test is in another module.
@pytest.fixture(scope="module")
def playwright_api() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright package is not installed (pip install -e '.[test]')")
    if not os.access(CHROMIUM, os.X_OK):
        _unavailable(f"no Chromium at {CHROMIUM} (apt-get install chromium, or set PATHCHASE_CHROMIUM)")
    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(playwright_api: Any) -> Iterator[Any]:
    b = playwright_api.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
    yield b
    b.close()


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("viewer")
    srv = Server(tmp, "--workers", "1", "--data-dir", str(tmp / "data"))
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def token_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("viewer-token")
    srv = Server(tmp, "--workers", "1", "--data-dir", str(tmp / "data"), env={"PATHCHASE_API_TOKEN": TOKEN})
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture
def page(browser: Any) -> Iterator[Page]:
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    ctx.set_default_timeout(30_000)
    yield Page(ctx.new_page())
    ctx.close()
