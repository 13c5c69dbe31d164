"""The docs' pictures of the viewer (docs/img/viewer-*.png), taken in headless Chromium against a
fresh ``pathchase serve``: ``.venv/bin/python tests/browser/screenshots.py [paper] [narrow] [sweep]``
(not a test; no names: all of them)."""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "service")]
from conftest import CHROMIUM, CHROMIUM_ARGS  # noqa: E402
from svc_helpers import Server, wait_until  # noqa: E402

OUT = HERE.parents[1] / "docs" / "img"
# A planner comparison as a new user runs one: two planners, both knowledge values, over the paper
# scenario and three generated traps, four seeds each (64 runs, 8 groups)
SWEEP: dict[str, Any] = {
    "name": "pso-ba vs predictive",
    "scenarios": ["paper", {"generate": "trap", "count": 3, "seed": 1}],
    "seeds": {"start": 0, "count": 4},
    "planners": ["pso-ba", "predictive"],
    "knowledge": ["sensors", "map"],
}


def paper(srv: Server, browser: Any) -> None:
    """1280 x 800: the paper scenario run from the form, at its capture."""
    from playwright.sync_api import expect

    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(srv.url + "/")
    expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"name": "paper"'))
    page.click("#run")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded")
    page.mouse.move(0, 0)
    page.screenshot(path=str(OUT / "viewer-paper.png"))


def narrow(srv: Server, browser: Any) -> None:
    """A narrow screen: u-trap replayed at an iteration where the chaser follows a wall."""
    from playwright.sync_api import expect

    page = browser.new_page(viewport={"width": 400, "height": 860})
    page.goto(srv.url + "/")
    page.wait_for_selector("#builtin option[value=u-trap]", state="attached")
    page.select_option("#builtin", "u-trap")
    expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"name": "u-trap"'))
    page.click("#run")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded")
    page.locator("#slider").fill("40")
    expect(page.locator("#now-chaser-mode")).to_have_attribute("data-mode", "oda")
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=str(OUT / "viewer-narrow.png"))


def sweep(srv: Server, browser: Any) -> None:
    """1280 x 800: a finished sweep's results in the main panel."""
    from playwright.sync_api import expect

    with srv.client() as c:
        sid = c.post("/v1/sweeps", json=SWEEP).json()["id"]
        wait_until(lambda: c.get(f"/v1/sweeps/{sid}").json()["status"] in ("succeeded", "failed"), 1800, "the sweep")
        groups = len(c.get(f"/v1/sweeps/{sid}/rows").json())
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(f"{srv.url}/?sweep={sid}")
    expect(page.locator("[data-testid=sweep-chart] [data-group-index]")).to_have_count(groups)
    page.mouse.move(0, 0)
    page.screenshot(path=str(OUT / "viewer-sweep.png"))


PICTURES = {"paper": paper, "narrow": narrow, "sweep": sweep}


def main(names: list[str]) -> None:
    from playwright.sync_api import expect, sync_playwright

    expect.set_options(timeout=60_000)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        srv = Server(Path(tmp), "--workers", "2", "--data-dir", str(Path(tmp) / "data")).start()
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            for name in names:
                PICTURES[name](srv, browser)
        finally:
            browser.close()
            srv.stop()
    for name in names:
        print(OUT / f"viewer-{name}.png", (OUT / f"viewer-{name}.png").stat().st_size, "bytes")


if __name__ == "__main__":
    wanted = sys.argv[1:] or list(PICTURES)
    unknown = [n for n in wanted if n not in PICTURES]
    if unknown:
        sys.exit(f"unknown picture(s) {', '.join(unknown)}; expected some of {', '.join(PICTURES)}")
    main(wanted)
