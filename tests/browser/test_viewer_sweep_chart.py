"""A sweep's results in the viewer's main panel, in headless Chromium at 1280 x 800 against a live
``pathchase serve``: the per-group chart (one mark per row of ``GET /v1/sweeps/{id}/rows``, its
dots the group's runs, its box and interval where the API's numbers put them, read off the
chart's own axis), facets and colours, the metric selector, the metric against a grid
parameter, the rows table (every column on the page, sortable, the CSV download), a dot opening
its run as a replay and back, and the chart filling in while a sweep runs.

Screenshots of each view are kept as test artefacts in ``out/browser/`` (or
``$PATHCHASE_ARTEFACTS``)."""

from __future__ import annotations

import os
import re
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from svc_helpers import TINY, Server, wait_until
from viewer_helpers import playwright_expect

# one worker runs the viewer's tests: one live server and one Chromium (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("browser")

expect = playwright_expect(timeout_ms=60_000)


ARTEFACTS = Path(os.environ.get("PATHCHASE_ARTEFACTS") or Path(__file__).resolve().parents[2] / "out" / "browser")
# Two scenario sets: the tiny chase, and the same with one iteration to spare, which the potential
# field misses with the sensors only (its capture takes 33 there): some runs without a capture.
SHORT = {**TINY, "name": "short", "max_iterations": 31}
PK_SPEC: dict[str, Any] = {
    "name": "planners by knowledge",
    "scenarios": [TINY, SHORT],
    "seeds": {"start": 0, "count": 3},
    "planners": ["pso-ba", "apf"],
    "knowledge": ["sensors", "map"],
}
GRID_SPEC: dict[str, Any] = {
    "name": "radius grid",
    "scenarios": [TINY],
    "seeds": {"start": 0, "count": 2},
    "planners": ["pso-ba", "apf"],
    "grid": {"capture_radius": [1.5, 2.0, 3.0]},
}
CHART = "[data-testid=sweep-chart]"


def shoot(page: Any, name: str) -> Path:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTEFACTS / f"{name}.png"
    page.mouse.move(0, 0)
    page.screenshot(path=str(path))
    return path


def finished(server: Server, spec: dict[str, Any]) -> dict[str, Any]:
    with server.client() as c:
        sid = c.post("/v1/sweeps", json=spec).json()["id"]
        wait_until(lambda: c.get(f"/v1/sweeps/{sid}").json()["status"] == "succeeded", 300, spec["name"])
        csv = c.get(f"/v1/sweeps/{sid}/runs", headers={"Accept": "text/csv"}).text
        return {"id": sid, "rows": c.get(f"/v1/sweeps/{sid}/rows").json(), "runs": c.get(f"/v1/sweeps/{sid}/runs").json(), "csv": csv}


@pytest.fixture(scope="module")
def pk(server: Server) -> Iterator[dict[str, Any]]:
    yield finished(server, PK_SPEC)


def open_sweep(page: Any, server: Server, sid: str) -> None:
    page.goto(server.url + "/")
    page.click("#tab-sweeps")
    page.locator(f"#sweeps-body tr[data-id='{sid}'] button").click()
    expect(page.locator("#sweep-view")).to_be_visible()
    expect(page.locator("#stage")).to_be_hidden()


def runs_of(sweep: dict[str, Any], row: dict[str, Any]) -> list[dict[str, Any]]:
    return [r for r in sweep["runs"] if r["group"] == row["group"]]


def y_axis(page: Any) -> Any:
    """value -> y on the chart, from the tick labels the chart prints and where it prints them."""
    ticks = page.locator(f"{CHART} g.facet").first.locator("text.tick:not(.none)")
    pts = [(float(t.text_content()), float(t.get_attribute("y")) - 4) for t in ticks.all()]
    assert len(pts) >= 2, pts
    (v0, y0), (v1, y1) = pts[0], pts[-1]
    return lambda v: y0 + (v - v0) * (y1 - y0) / (v1 - v0)


def test_planner_by_knowledge_chart_one_mark_per_group(page: Any, server: Server, pk: dict[str, Any]) -> None:
    rows = pk["rows"]
    assert len(rows) == 8 and any(r["capture_ratio"] is None for r in pk["runs"])
    open_sweep(page, server, pk["id"])
    expect(page.locator("#sweep-title")).to_have_text("planners by knowledge — succeeded")
    marks = page.locator(f"{CHART} [data-group-index]")
    expect(marks).to_have_count(len(rows))
    assert sorted(int(m.get_attribute("data-group-index")) for m in marks.all()) == list(range(len(rows)))
    expect(page.locator("#sweep-metric")).to_have_value("capture ratio")
    shot = shoot(page, "sweep-chart-planners-by-knowledge")

    y = y_axis(page)
    colours: dict[str, set[str]] = {}
    for i, row in enumerate(rows):
        mark = page.locator(f"{CHART} [data-group-index='{i}']")
        mine = runs_of(pk, row)
        # every run of the group is one of its dots (or a cross above the plot when it has no capture)
        dots = mark.locator("[data-run-index]")
        assert sorted(int(d.get_attribute("data-run-index")) for d in dots.all()) == sorted(r["index"] for r in mine)
        values = [r["capture_ratio"] for r in mine if r["capture_ratio"] is not None]
        expect(mark.locator("circle.run")).to_have_count(len(values))
        expect(mark.locator("path.run")).to_have_count(len(mine) - len(values))
        for d in mark.locator("circle.run").all():
            run = next(r for r in mine if r["index"] == int(d.get_attribute("data-run-index")))
            assert float(d.get_attribute("cy")) == pytest.approx(y(run["capture_ratio"]), abs=1.0)
        colours.setdefault(row["group"]["planner"], set()).update(d.get_attribute("fill") for d in mark.locator("circle.run").all())
        # the facet it is drawn in is its knowledge value
        facet = page.locator(f"{CHART} g.facet:has([data-group-index='{i}'])")
        assert facet.get_attribute("data-facet") == f"knowledge: {row['group']['knowledge']}"
        # the scenario-set label nearest to it along x names its set
        box = mark.bounding_box()
        labels = facet.locator("text.cluster-label").all()
        nearest = min(labels, key=lambda t: abs(t.bounding_box()["x"] + t.bounding_box()["width"] / 2 - box["x"] - box["width"] / 2))
        assert nearest.text_content() == row["group"]["scenarios"]
        if not values:
            expect(mark.locator("rect.box")).to_have_count(0)
            continue
        # the box: quartiles and median of the runs' values; beside it the API's mean and 95 % interval
        q1, med, q3 = np.percentile(values, [25, 50, 75])
        assert med == pytest.approx(statistics.median(values))
        line = mark.locator("line.median")
        assert float(line.get_attribute("y1")) == pytest.approx(y(med), abs=1.0)
        rect = mark.locator("rect.box")
        top, height = float(rect.get_attribute("y")), float(rect.get_attribute("height"))
        assert top == pytest.approx(y(q3), abs=1.0) and top + height == pytest.approx(max(y(q1), top + 1), abs=1.0)
        lo, hi = row["capture_ratio_ci95"]
        bar = mark.locator("line.ci-bar")
        assert sorted([float(bar.get_attribute("y1")), float(bar.get_attribute("y2"))]) == pytest.approx(sorted([y(lo), y(hi)]), abs=1.0)
    # one colour per planner, and not the same for both
    assert all(len(c) == 1 for c in colours.values()), colours
    assert len({next(iter(c)) for c in colours.values()}) == 2
    expect(page.locator("#sweep-legend li[data-planner]")).to_have_text(["pso-ba", "apf"])
    expect(page.locator("#sweep-chart-note")).to_contain_text("24 runs in 8 groups")

    # another metric: the dots move to the runs' iteration counts; no interval (the API has none)
    page.select_option("#sweep-metric", "iterations")
    expect(page.locator(CHART)).to_have_attribute("data-metric", "iterations")
    expect(marks).to_have_count(len(rows))
    expect(page.locator(f"{CHART} .ci")).to_have_count(0)
    expect(page.locator("#sweep-chart-note")).to_contain_text("no interval for iterations")
    y = y_axis(page)
    by_index = {r["index"]: r for r in pk["runs"]}
    dots = page.locator(f"{CHART} circle.run")
    expect(dots).to_have_count(len(pk["runs"]))
    for d in dots.all():
        assert float(d.get_attribute("cy")) == pytest.approx(y(by_index[int(d.get_attribute("data-run-index"))]["iterations"]), abs=1.0)
    page.select_option("#sweep-metric", "success rate")
    expect(page.locator(f"{CHART} .ci")).to_have_count(len(rows))
    assert page.errors == [], page.errors
    assert shot.stat().st_size > 10_000


def test_rows_table_every_column_on_the_page_sorted_and_csv(page: Any, server: Server, pk: dict[str, Any]) -> None:
    rows = pk["rows"]
    open_sweep(page, server, pk["id"])
    body = page.locator("#sweep-rows-body tr")
    expect(body).to_have_count(len(rows))
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.locator("#sweep-rows").screenshot(path=str(ARTEFACTS / "sweep-rows-table.png"))
    # every column is on the page at 1280 px: nothing scrolls sideways, every heading inside the viewport
    width = page.viewport_size["width"]
    wrap = page.locator(".rows-wrap")
    assert wrap.evaluate("e => e.scrollWidth <= e.clientWidth"), wrap.evaluate("e => [e.scrollWidth, e.clientWidth]")
    assert page.evaluate("document.documentElement.scrollWidth") <= width
    heads = page.locator("#sweep-rows-head th")
    texts = heads.all_inner_texts()
    for name in ("scenarios", "planner", "knowledge", "runs", "success", "capture ratio", "path ratio", "95 % CI", "mean", "median",
                 "timeouts", "collisions", "ms / iteration"):
        assert name in texts, (name, texts)
    for th in heads.all():
        b = th.bounding_box()
        assert b and b["x"] >= 0 and b["x"] + b["width"] <= width, (th.inner_text(), b)
    # the numbers are the API's: success rate and capture ratio with their 95 % intervals
    for tr in body.all():
        row = rows[int(tr.get_attribute("data-group-index"))]
        cells = tr.locator("td").all_inner_texts()
        assert cells[:3] == [row["group"]["scenarios"], row["group"]["planner"], row["group"]["knowledge"]]
        assert cells[3] == str(row["runs"]) and float(cells[4]) == pytest.approx(row["success_rate"], abs=5e-4)
        lo, hi = (float(v) for v in cells[5].split("–"))
        assert (lo, hi) == pytest.approx(tuple(row["success_rate_ci95"]), abs=5e-4)
        if row["mean_capture_ratio"] is None:
            assert cells[6] == cells[7] == "–"
        else:
            assert float(cells[6]) == pytest.approx(row["mean_capture_ratio"], abs=5e-4)
            assert tuple(float(v) for v in cells[7].split("–")) == pytest.approx(tuple(row["capture_ratio_ci95"]), abs=5e-4)

    # sorting by the mean capture ratio: ascending, then descending; groups without one last either way
    def order() -> list[int]:
        return [int(tr.get_attribute("data-group-index")) for tr in body.all()]

    def expected(reverse: bool) -> list[int]:
        have = [i for i, r in enumerate(rows) if r["mean_capture_ratio"] is not None]
        none = [i for i, r in enumerate(rows) if r["mean_capture_ratio"] is None]
        return sorted(have, key=lambda i: (rows[i]["mean_capture_ratio"], i) if not reverse else (-rows[i]["mean_capture_ratio"], i)) + none

    assert order() == list(range(len(rows)))
    head = page.locator("#sweep-rows-head th[data-col='6']")
    expect(head).to_have_text("mean")
    head.locator("button").click()
    expect(head).to_have_attribute("aria-sort", "ascending")
    assert order() == expected(False)
    head.locator("button").click()
    expect(head).to_have_attribute("aria-sort", "descending")
    assert order() == expected(True)

    # the CSV button saves the API's CSV of the runs
    with page.expect_download() as dl:
        page.click("#sweep-csv")
    saved = Path(dl.value.path()).read_text()
    assert saved == pk["csv"] and saved.count("\n") == len(pk["runs"]) + 1
    assert dl.value.suggested_filename.endswith(".csv")
    assert page.errors == [], page.errors


def test_a_dot_opens_its_run_as_a_replay_and_back(page: Any, server: Server, pk: dict[str, Any]) -> None:
    # a run of the potential field with the map, on the short set
    run = next(r for r in pk["runs"] if r["group"] == {"scenarios": "short", "planner": "apf", "knowledge": "map"})
    with server.client() as c:
        result = c.get(f"/v1/sweeps/{pk['id']}/runs/{run['index']}/result").json()
    open_sweep(page, server, pk["id"])
    page.locator(f"{CHART} [data-run-index='{run['index']}']").click()
    status = page.locator("#run-status")
    expect(status).to_have_attribute("data-status", "succeeded")
    expect(status).to_have_attribute("data-run", str(run["index"]))
    expect(page.locator("#sweep-view")).to_be_hidden()
    expect(page.locator("#view")).to_be_visible()
    n = result["iterations"]
    assert result["outcome"] == "captured" and result["capture_iteration"] == run["capture_iteration"]
    expect(status).to_contain_text(f"Run {run['index']} of planners by knowledge (short, seed {run['seed']}")
    expect(status).to_contain_text(f"Captured at iteration {result['capture_iteration']}.")
    expect(page.locator("#result-iterations")).to_have_text(str(n))
    expect(page.locator("#slider")).to_have_attribute("max", str(n))
    tx, ty = result["trajectories"]["target"][n]
    expect(page.locator("#readout")).to_contain_text(f"target ({tx:.2f}, {ty:.2f})")
    assert re.search(rf"[?&]sweep={pk['id']}&run={run['index']}\b", page.url), page.url
    # the replay plays: the slider moves it back to the start
    page.locator("#slider").fill("0")
    expect(page.locator("#now-iteration")).to_have_text(f"0 of {n}")
    shoot(page, "sweep-run-replay")

    back = page.locator("#sweep-back")
    expect(back).to_have_text("← Back to planners by knowledge")
    back.click()
    expect(page.locator("#sweep-view")).to_be_visible()
    expect(page.locator("#stage")).to_be_hidden()
    expect(page.locator(f"{CHART} [data-group-index]")).to_have_count(len(pk["rows"]))
    expect(page.locator(f"{CHART} [data-run-index='{run['index']}']")).to_be_focused()
    # and the Compose tab brings the stage back
    page.click("#tab-compose")
    expect(page.locator("#stage")).to_be_visible()
    expect(page.locator("#sweep-view")).to_be_hidden()
    assert page.errors == [], page.errors


def test_grid_sweep_chart_and_metric_against_the_parameter(page: Any, server: Server) -> None:
    sweep = finished(server, GRID_SPEC)
    rows = sweep["rows"]
    open_sweep(page, server, sweep["id"])
    expect(page.locator(f"{CHART} [data-group-index]")).to_have_count(len(rows))
    # one slot per planner and radius, labelled with the radius under the axis
    expect(page.locator(f"{CHART} text.slot-label")).to_have_text(["capture_radius", "1.5", "2", "3", "1.5", "2", "3"])
    expect(page.locator("#sweep-param-box")).to_be_visible()
    expect(page.locator("#sweep-param")).to_have_value("capture_radius")
    expect(page.locator("#sweep-plot-note")).to_have_text("capture ratio (mean, band: 95 % bootstrap interval) against capture_radius")
    plot = page.locator("#sweep-plot")
    expect(plot.locator("g.series")).to_have_count(2)
    box = plot.bounding_box()
    assert box and box["width"] > 800 and box["height"] >= 280  # large, not the side column's thumbnail
    for planner in ("pso-ba", "apf"):
        g = plot.locator(f"g.series[data-series*='planner={planner}']")
        expect(g.locator("circle")).to_have_count(3)
        band = g.locator("polygon.band").get_attribute("points")
        assert band and len(band.split()) == 6
    page.locator("#sweep-param-box").scroll_into_view_if_needed()
    shoot(page, "sweep-grid-parameter")
    # a metric without an interval from the API: the band is the runs' quartiles, and says so
    page.select_option("#sweep-metric", "iterations")
    expect(page.locator("#sweep-plot-note")).to_have_text("iterations (median of the runs, band: quartiles) against capture_radius")
    expect(plot.locator("g.series")).to_have_count(2)
    assert page.errors == [], page.errors


def test_the_chart_fills_in_while_the_sweep_runs(page: Any, server: Server) -> None:
    # 20 ms per iteration (the __slow__ fault injection): about a second a run, 12 runs
    spec = {"name": "live", "scenarios": [{**TINY, "name": "__slow__"}], "seeds": {"start": 0, "count": 6}, "planners": ["pso-ba", "apf"]}
    streams: list[str] = []
    page.on("request", lambda r: streams.append(r.url) if r.url.endswith("/events") else None)
    with server.client() as c:
        sid = c.post("/v1/sweeps", json=spec).json()["id"]
        page.goto(f"{server.url}/?sweep={sid}")
        dots = page.locator(f"{CHART} [data-run-index]")
        seen: list[tuple[str, int]] = []
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            status = page.locator("#sweep-title").get_attribute("data-status") or ""
            seen.append((status, dots.count()))
            if status == "running" and 0 < seen[-1][1] < 12 and not any(s == "running" and 0 < n < 12 for s, n in seen[:-1]):
                shoot(page, "sweep-live")
            if status == "succeeded":
                break
            page.wait_for_timeout(150)
        rows = c.get(f"/v1/sweeps/{sid}/rows").json()
    # while it ran, the chart held some of the runs but not all; at the end every one, one mark per group
    assert any(s == "running" and 0 < n < 12 for s, n in seen), seen
    counts = [n for _, n in seen]
    assert counts == sorted(counts), seen  # it only grows
    expect(dots).to_have_count(12)
    expect(page.locator(f"{CHART} [data-group-index]")).to_have_count(len(rows))
    expect(page.locator("#sweep-progress-text")).to_contain_text("12 done, 0 failed, 12 runs")
    assert f"{server.url}/v1/sweeps/{sid}/events" in streams, streams
    assert page.errors == [], page.errors
