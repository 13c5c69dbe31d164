"""The viewer's Sweeps tab in headless Chromium against a live ``pathchase serve``: the list with
progress, the rows table (checked against the API's rows), and the plot of a metric against a
grid parameter with its confidence band (checked against the rows' means and intervals)."""

from __future__ import annotations

import re
from typing import Any

import pytest
from svc_helpers import TINY, Server, wait_until
from viewer_helpers import playwright_expect

# one worker runs the viewer's tests: one live server and one Chromium (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("browser")

expect = playwright_expect(timeout_ms=60_000)


SPEC: dict[str, Any] = {
    "name": "radius study",
    "scenarios": [TINY],
    "seeds": {"start": 0, "count": 3},
    "planners": ["pso-ba", "apf"],
    "grid": {"capture_radius": [1.5, 2.0, 3.0]},
}


def test_sweeps_tab_lists_progress_rows_and_plot(page: Any, server: Server) -> None:
    with server.client() as c:
        sweep = c.post("/v1/sweeps", json=SPEC).json()
        wait_until(lambda: c.get(f"/v1/sweeps/{sweep['id']}").json()["status"] == "succeeded", 240, "the sweep")
        rows = c.get(f"/v1/sweeps/{sweep['id']}/rows").json()
    page.goto(server.url + "/")
    page.click("#tab-sweeps")
    expect(page.locator("#panel-sweeps")).to_be_visible()
    item = page.locator(f"#sweeps-body tr[data-id='{sweep['id']}']")
    expect(item).to_contain_text("succeeded · 18/18")
    expect(item.locator("progress")).to_have_attribute("value", "18")
    item.locator("button").click()
    expect(page.locator("#sweep-title")).to_have_text("radius study — succeeded")
    expect(page.locator("#sweep-progress-text")).to_contain_text("18 done, 0 failed, 18 runs")

    # the rows table: one line per group, the API's numbers
    body = page.locator("#sweep-rows-body tr")
    expect(body).to_have_count(len(rows))
    heads = page.locator("#sweep-rows-head th").all_inner_texts()
    assert heads[:3] == ["scenarios", "planner", "capture_radius"]
    for i, row in enumerate(rows):
        cells = body.nth(i).locator("td").all_inner_texts()
        assert cells[1] == row["group"]["planner"] and float(cells[2]) == row["group"]["capture_radius"]
        assert cells[3] == str(row["runs"]) and float(cells[4]) == pytest.approx(row["success_rate"], abs=5e-4)

    # the plot: success rate against capture_radius, one series per planner, each with a band
    page.select_option("#sweep-metric", "success rate")
    expect(page.locator("#sweep-param")).to_have_value("capture_radius")
    expect(page.locator("#sweep-plot-note")).to_contain_text("against capture_radius")
    series = page.locator("#sweep-plot g.series")
    expect(series).to_have_count(2)
    for planner in ("pso-ba", "apf"):
        g = page.locator(f"#sweep-plot g.series[data-series*='planner={planner}']")
        expect(g.locator("circle")).to_have_count(3)
        band = g.locator("polygon.band").get_attribute("points")
        assert band and len(band.split()) == 6  # upper and lower edge over the 3 grid values
        mine = sorted((r for r in rows if r["group"]["planner"] == planner), key=lambda r: r["group"]["capture_radius"])
        ys = [float(p.get_attribute("cy")) for p in g.locator("circle").all()]
        # a higher mean is drawn higher (a smaller y); equal means at the same height
        for (a, ya), (b, yb) in zip(zip(mine, ys), list(zip(mine, ys))[1:]):
            if a["success_rate"] < b["success_rate"]:
                assert ya > yb
            elif a["success_rate"] == b["success_rate"]:
                assert ya == pytest.approx(yb)
        # the band holds the mean: lower edge below (larger y) or at the line, upper edge above
        pts = [tuple(map(float, p.split(","))) for p in band.split()]
        upper, lower = pts[:3], pts[3:][::-1]
        for (ux, uy), (lx, ly), y in zip(upper, lower, ys):
            assert ux == pytest.approx(lx) and uy <= y + 1e-6 <= ly + 2e-6
    page.select_option("#sweep-metric", "capture ratio")
    expect(page.locator("#sweep-plot-note")).to_have_text(re.compile("capture ratio|No capture ratio"))
    assert page.errors == [], page.errors
