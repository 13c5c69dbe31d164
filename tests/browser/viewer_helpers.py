"""Helpers of the viewer tests: the canvas as pixels, colour counts."""

from __future__ import annotations

import io
import os
from typing import Any

import numpy as np
import pytest

TOKEN = "viewer-s3cret"  # PATHCHASE_API_TOKEN of the token_server fixture


def playwright_expect(timeout_ms: int) -> Any:
    """Playwright's ``expect`` with its default timeout set; called at a test module's import, it
    skips the module where Playwright is not installed (outside CI: in CI the tests must run)."""
    try:
        from playwright.sync_api import expect
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("the playwright package is not installed (pip install -e '.[test]')", allow_module_level=True)
    expect.set_options(timeout=timeout_ms)
    return expect


class Page:
    """A Playwright page plus what its console said."""

    def __init__(self, page: Any) -> None:
        self.page = page
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.page, name)

    def errors_except(self, *allowed: str) -> list[str]:
        return [e for e in self.errors if not any(a in e for a in allowed)]


def canvas_image(page: Any) -> Any:
    """The canvas as a PIL image (RGB), from a screenshot of the element."""
    from PIL import Image

    return Image.open(io.BytesIO(page.locator("#view").screenshot())).convert("RGB")


def count_colour(img: Any, hex_colour: str, tol: int = 12) -> int:
    """Pixels within ``tol`` (per channel) of a colour."""
    want = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    px = np.asarray(img, dtype=int)
    return int((np.abs(px - want) <= tol).all(axis=-1).sum())


def changed_pixels(a: Any, b: Any) -> int:
    """Pixels that differ between two images of the same size."""
    return int((np.asarray(a, dtype=int) != np.asarray(b, dtype=int)).any(axis=-1).sum())
