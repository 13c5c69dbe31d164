"""The README's pictures of the viewer (docs/img/viewer-*.png), taken in headless Chromium against a
fresh ``pathchase serve``: ``.venv/bin/python tests/browser/screenshots.py`` (not a test)."""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "service")]
from conftest import CHROMIUM, CHROMIUM_ARGS  # noqa: E402
from svc_helpers import Server  # noqa: E402

OUT = HERE.parents[1] / "docs" / "img"


def main() -> None:
    from playwright.sync_api import expect, sync_playwright

    expect.set_options(timeout=60_000)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        srv = Server(Path(tmp), "--workers", "1", "--data-dir", str(Path(tmp) / "data")).start()
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            # 1280 x 800: the paper scenario run from the form, at its capture
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(srv.url + "/")
            expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"name": "paper"'))
            page.click("#run")
            expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded")
            page.mouse.move(0, 0)
            page.screenshot(path=str(OUT / "viewer-paper.png"))

            # a narrow screen: u-trap replayed at an iteration where the chaser follows a wall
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
        finally:
            browser.close()
            srv.stop()
    for name in ("viewer-paper.png", "viewer-narrow.png"):
        print(OUT / name, (OUT / name).stat().st_size, "bytes")


if __name__ == "__main__":
    main()
