"""The viewer end to end: real headless Chromium against a live ``pathchase serve``.

Compose and run the paper scenario from the form, watch it to the capture, check the DOM against
the API's result and the canvas's pixels; 422 field errors next to their fields; replay (slider,
keyboard, play/pause), downloads; a live job drawn while it runs and cancelled from the jobs list;
the API token; a narrow screen. No console errors anywhere (but the 422s the bad-input test asks for).
"""

from __future__ import annotations

import json
import re
import time
from typing import Any

import pytest
from PIL import Image
from svc_helpers import LONG, Server, wait_status
from viewer_helpers import TOKEN, Page, canvas_image, changed_pixels, count_colour, playwright_expect

# one worker runs the viewer's tests: one live server and one Chromium (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("browser")

expect = playwright_expect(timeout_ms=30_000)

# ~650 iterations at 20 ms each (the __slow__ fault injection): a job that runs ~13 s, long enough
# to watch and cancel on a loaded machine
SLOW: dict[str, Any] = {
    **LONG,
    "room": {"xmin": 0, "ymin": 0, "xmax": 1000, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [500, 20], "radius": 4}],
    "target": {"start": [980, 20], "goal": [990, 30], "step": 1.0},
    "max_iterations": 1000,
    "seed": 2**53 + 1,  # a seed JavaScript's numbers cannot hold: sent as typed
}
COLOURS = {"target": "#0072B2", "chaser": "#D55E00", "static": "#333333", "dynamic": "#009E73"}
LOAD_422 = "status of 422"  # Chromium logs every failed fetch as a console error



def open_viewer(page: Any, url: str, query: str = "") -> None:
    page.goto(f"{url}/{query}")
    page.wait_for_selector("#builtin option[value=paper]", state="attached")
    expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"name": "paper"'))


def job_id(page: Any) -> str:
    m = re.search(r"[?&]job=([0-9a-f]{32})", page.url)
    assert m, page.url
    return m.group(1)


def submit_api(server: Server, doc: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    with server.client() as c:
        jid = c.post("/v1/jobs", json=doc).json()["id"]
        wait_status(c, jid, {"succeeded"})
        return jid, c.get(f"/v1/jobs/{jid}/result").json()


def test_paper_from_the_form_to_the_capture(page: Any, server: Server) -> None:
    open_viewer(page, server.url)
    page.select_option("#builtin", "paper")
    page.fill("#f-seed", "1")
    page.click("#run")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded", timeout=60_000)
    jid = job_id(page)
    with server.client() as c:
        result = c.get(f"/v1/jobs/{jid}/result").json()
    n = result["iterations"]
    assert result["outcome"] == "captured" and n > 20
    expect(page.locator("#run-status")).to_have_text(f"Captured at iteration {result['capture_iteration']}.")
    expect(page.locator("#result-iterations")).to_have_text(str(n))
    expect(page.locator("#slider")).to_have_attribute("max", str(n))
    expect(page.locator("#slider")).to_have_value(str(n))  # the capture is what is shown
    expect(page.locator("#now-iteration")).to_have_text(f"{n} of {n}")
    expect(page.locator("#progress-text")).to_have_text(f"{n} / {n}")
    expect(page.locator("#now-chaser-mode")).to_have_text("PSO–BA")
    mc = result["metrics"]["chaser"]
    expect(page.locator("#metrics-body")).to_contain_text(f"{mc['path_length']:.1f}")
    tx, ty = result["trajectories"]["target"][n]
    expect(page.locator("#readout")).to_contain_text(f"target ({tx:.2f}, {ty:.2f})")

    img = canvas_image(page)
    counts = {name: count_colour(img, hexc) for name, hexc in COLOURS.items()}
    assert counts["static"] > 2000, counts      # six static obstacles
    assert counts["dynamic"] > 200, counts      # four moving ones
    assert counts["target"] > 150, counts       # both trails (and robots)
    assert counts["chaser"] > 150, counts

    page.click("#tab-jobs")
    row = page.locator(f"#jobs-body tr[data-id='{jid}']")
    expect(row).to_have_attribute("data-status", "succeeded")
    expect(row).to_have_class(re.compile(r"\bcurrent\b"))
    assert page.errors == []


def test_422_field_errors_next_to_their_fields(page: Any, server: Server) -> None:
    open_viewer(page, server.url)
    # a planner constant out of its bounds: pydantic's error, on planner.w2
    page.fill("#f-planner_w2", "3")
    expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"w2": 3'))
    page.click("#run")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "invalid")
    err = page.locator("[data-field='planner.w2'] .field-error")
    expect(err).to_be_visible()
    expect(err).to_contain_text("less than or equal to 1")
    expect(page.locator("#f-planner_w2")).to_have_attribute("aria-invalid", "true")
    expect(page.locator("#f-planner_w2")).to_be_focused()

    # the geometry check: the target's start inside the first static obstacle
    page.fill("#f-planner_w2", "")
    page.fill("#f-target_start-x", "50")
    page.fill("#f-target_start-y", "100")
    expect(page.locator("[data-field='planner.w2'] .field-error")).to_be_hidden()  # editing clears it
    page.click("#run")
    err = page.locator("[data-field='target.start'] .field-error")
    expect(err).to_have_text("inside static_obstacles[0]")
    expect(err).to_be_visible()
    # next to the field: in the same box as its inputs, and what they are described by
    box = page.locator("[data-field='target.start']")
    expect(box.locator("#f-target_start-x")).to_have_attribute("aria-invalid", "true")
    assert "err-target_start" in (page.get_attribute("#f-target_start-y", "aria-describedby") or "")
    expect(page.locator("#run-status")).to_contain_text("target.start: inside static_obstacles[0]")

    # an error on a path the form has no input for goes next to the JSON text, with its path
    doc = json.loads(page.input_value("#scenario-json"))
    doc["target"]["start"] = [120, 120]
    doc["static_obstacles"][1]["radius"] = -1
    page.fill("#scenario-json", json.dumps(doc))
    page.click("#run")
    err = page.locator("[data-field='document'] .field-error")
    expect(err).to_contain_text("static_obstacles[1].radius")

    # not even JSON: said before anything is sent
    page.fill("#scenario-json", "{nope")
    page.click("#run")
    expect(err).to_contain_text("not valid JSON")
    assert page.errors_except(LOAD_422) == []
    assert len(page.errors) == 3  # the three 422 answers


def test_replay_slider_keyboard_and_downloads(page: Any, server: Server) -> None:
    jid, result = submit_api(server, {**_paper(server), "seed": 4})
    n = result["iterations"]
    open_viewer(page, server.url, f"?job={jid}")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded")
    readout = page.locator("#readout")
    traj = result["trajectories"]

    page.locator("#slider").fill("0")
    expect(readout).to_have_attribute("data-k", "0")
    at0 = canvas_image(page)
    page.locator("#slider").fill("60")
    expect(readout).to_have_attribute("data-k", "60")
    tx, ty = traj["target"][60]
    hx, hy = traj["chaser"][60]
    expect(readout).to_have_text(f"iteration 60: target ({tx:.2f}, {ty:.2f}), chaser ({hx:.2f}, {hy:.2f})")
    at60 = canvas_image(page)
    assert at0.size == at60.size
    assert changed_pixels(at0, at60) > 500  # the robots (and their trails, the moving obstacles) moved
    assert count_colour(at60, COLOURS["chaser"]) > count_colour(at0, COLOURS["chaser"])  # a longer trail

    # keyboard: arrows step, Shift+arrow steps 10, Home / End, Space plays and pauses
    page.locator("#stage").focus()
    page.keyboard.press("ArrowRight")
    expect(readout).to_have_attribute("data-k", "61")
    page.keyboard.press("Shift+ArrowLeft")
    expect(readout).to_have_attribute("data-k", "51")
    page.keyboard.press("Home")
    expect(readout).to_have_attribute("data-k", "0")
    page.keyboard.press("Space")
    expect(page.locator("#play")).to_have_attribute("aria-label", "pause")
    expect(readout).not_to_have_attribute("data-k", "0")
    page.keyboard.press("Space")
    expect(page.locator("#play")).to_have_attribute("aria-label", "play")
    k = int(readout.get_attribute("data-k"))
    time.sleep(0.3)
    assert int(readout.get_attribute("data-k")) == k  # paused
    page.keyboard.press("End")
    expect(readout).to_have_attribute("data-k", str(n))
    page.keyboard.press("+")
    expect(page.locator("#speed")).to_have_value("2")
    page.keyboard.press("-")
    page.keyboard.press("-")
    expect(page.locator("#speed")).to_have_value("0.5")

    with page.expect_download() as dl:
        page.click("#dl-json")
    assert json.loads(open(dl.value.path()).read()) == result
    assert dl.value.suggested_filename == f"pathchase-paper-{jid[:8]}.json"
    with page.expect_download() as dl:
        page.click("#dl-png")
    png = Image.open(dl.value.path())
    assert png.format == "PNG"
    assert png.size == (int(page.get_attribute("#view", "width")), int(page.get_attribute("#view", "height")))
    assert dl.value.suggested_filename.endswith(f"-k{n}.png")
    assert page.errors == []


def test_modes_and_sensor_rays_match_the_planner(page: Any, server: Server) -> None:
    """u-trap: the chaser follows walls (ODA). The page's mode is the result's, and the sensor
    readings it computes in the browser are planner_core.paper.sensors.sense's, at every iteration."""
    import numpy as np

    from planner_core.documents import parse_scenario
    from planner_core.paper.sensors import sense
    from planner_core.world.truth import World

    with server.client() as c:
        doc = c.get("/v1/scenarios/u-trap").json()
    jid, result = submit_api(server, doc)
    modes = result["modes"]["chaser"]
    oda = [k for k in range(1, result["iterations"] + 1) if modes[k - 1] == "oda"]
    assert oda, "u-trap should make the chaser follow a wall"
    open_viewer(page, server.url, f"?job={jid}")
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded")
    k = oda[len(oda) // 2]
    page.locator("#slider").fill(str(k))
    expect(page.locator("#now-chaser-mode")).to_have_text("ODA (wall following)")
    expect(page.locator("#now-chaser-mode")).to_have_attribute("data-mode", "oda")

    sc = result["scenario"]
    n, sr = sc["planner"]["n_sensors"], sc["planner"]["sensing_range"]
    world = World.from_scenario(parse_scenario(sc))
    chaser = result["trajectories"]["chaser"]
    ks = list(range(result["iterations"] + 1))
    offsets = [[o[k] for o in result["dynamic_obstacle_offsets"]] for k in ks]
    browser_ranges = page.evaluate(
        """async ([sc, points, offsets, n, sr]) => {
             const m = await import(location.origin + "/viewer/scene.js");
             const prep = m.prepareObstacles(sc);
             return points.map((p, i) => m.sense(prep, offsets[i], p, n, sr).map((s) => s.range));
           }""",
        [sc, [chaser[k] for k in ks], offsets, n, sr],
    )
    ours = np.array([sense(world, np.array(chaser[k]), k, n, sr).ranges for k in ks])
    theirs = np.array(browser_ranges)
    assert theirs.shape == ours.shape
    assert (ours < sr).sum() > 100  # the walls are in sight most of the time
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-7)
    firing = int((ours[k] < sr).sum())
    expect(page.locator("#now-sensors")).to_contain_text(f"{firing} of {n} see an obstacle")
    assert page.errors == []


def test_live_job_drawn_then_cancelled_from_the_jobs_list(page: Any, server: Server) -> None:
    open_viewer(page, server.url)
    page.fill("#scenario-json", json.dumps(SLOW))  # pasted
    expect(page.locator("#f-target_start-x")).to_have_value("980")
    page.click("#run")
    status = page.locator("#run-status")
    expect(status).to_have_attribute("data-status", "running")
    expect(status).to_contain_text(re.compile(r"Running: iteration [1-9]\d* of 1000"))
    expect(page.locator("#live")).to_be_visible()
    expect(page.locator("#now-chaser-mode")).not_to_have_text("—")
    expect(page.locator("#readout")).not_to_have_attribute("data-k", "0")
    img = canvas_image(page)
    assert count_colour(img, COLOURS["chaser"]) > 20 and count_colour(img, COLOURS["static"]) > 20
    jid = job_id(page)

    page.click("#tab-jobs")
    row = page.locator(f"#jobs-body tr[data-id='{jid}']")
    expect(row).to_have_attribute("data-status", "running")
    row.get_by_role("button", name=re.compile("^cancel job")).click()
    expect(status).to_have_attribute("data-status", "cancelled")
    expect(status).to_contain_text(re.compile(r"Cancelled at iteration \d+"))
    expect(row).to_have_attribute("data-status", "cancelled")
    expect(page.locator("#live")).to_be_hidden()
    k = int(page.locator("#slider").get_attribute("max"))
    assert 0 < k < 1000
    with server.client() as c:
        rec = c.get(f"/v1/jobs/{jid}").json()
        assert rec["status"] == "cancelled" and rec["seed"] == 2**53 + 1
    row.get_by_role("button", name=re.compile("^delete job")).click()  # finished: it can go
    expect(row).to_have_count(0)
    with server.client() as c:
        assert c.get(f"/v1/jobs/{jid}").status_code == 404
    assert page.errors == []


def test_api_token_entered_on_the_page(page: Any, token_server: Server) -> None:
    page.goto(token_server.url + "/")
    banner = page.locator("#banner")
    expect(banner).to_be_visible()
    expect(banner).to_contain_text("needs an API token")
    page.fill("#token", TOKEN)
    page.click("#token-use")
    expect(banner).to_be_hidden()
    expect(page.locator("#scenario-json")).to_have_value(re.compile(r'"name": "paper"'))
    page.click("#run")  # the events come through fetch with the Authorization header
    expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded", timeout=60_000)
    expect(page.locator("#result-iterations")).to_have_text(re.compile(r"^\d+$"))
    assert page.errors_except("status of 401") == []


@pytest.mark.parametrize("viewport", [{"width": 390, "height": 844}])
def test_narrow_screen(browser: Any, server: Server, viewport: dict[str, int]) -> None:
    ctx = browser.new_context(viewport=viewport)
    try:
        page = Page(ctx.new_page())
        open_viewer(page, server.url)
        page.click("#run")
        expect(page.locator("#run-status")).to_have_attribute("data-status", "succeeded", timeout=60_000)
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= viewport["width"], width  # no sideways scrolling
        box = page.locator("#view").bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= viewport["width"]
        assert box["width"] > 0.8 * viewport["width"]
        assert count_colour(canvas_image(page), COLOURS["chaser"]) > 50
        page.locator("#run").scroll_into_view_if_needed()
        expect(page.locator("#run")).to_be_in_viewport()
        assert page.errors == []
    finally:
        ctx.close()


def _paper(server: Server) -> dict[str, Any]:
    with server.client() as c:
        return c.get("/v1/scenarios/paper").json()


def test_a_plugins_list_and_nested_settings_are_edited_as_json(page: Any, server: Server) -> None:
    # a catalogue with a plugin whose settings are a list and a nested model (GET /v1/planners as
    # a server with such a plugin installed answers it)
    with server.client() as c:
        catalogue = c.get("/v1/planners").json()
    catalogue["planners"].append({
        "name": "listy", "distribution": "a-plugin", "version": "1.0", "summary": "Headings from a list.", "error": None,
        "settings": {"offsets": {"type": "array", "default": [0.0, 0.5], "description": "Heading offsets (rad)."},
                     "weights": {"type": "object", "default": {"goal": 1.0}, "description": "Cost weights."}},
    })
    page.route("**/v1/planners", lambda route: route.fulfill(status=200, content_type="application/json",
                                                             body=json.dumps(catalogue)))
    open_viewer(page, server.url)
    page.select_option("#f-planner_algorithm", "listy")
    page.click("#more-planner summary")  # its settings other than the paper's are under "more"
    offsets, weights = page.locator("#f-planner_offsets"), page.locator("#f-planner_weights")
    expect(offsets).to_have_attribute("type", "text")
    expect(offsets).to_have_attribute("placeholder", "[0,0.5]")
    expect(weights).to_have_attribute("placeholder", '{"goal":1}')
    offsets.fill("[0.1, -0.2, 0.3]")
    weights.fill('{"goal": 2, "clearance": 0.5}')
    doc = json.loads(page.input_value("#scenario-json"))
    assert doc["planner"]["offsets"] == [0.1, -0.2, 0.3] and doc["planner"]["weights"] == {"goal": 2, "clearance": 0.5}
    # and back: the document's value shown in its field
    doc["planner"]["offsets"] = [1.5]
    page.fill("#scenario-json", json.dumps(doc))
    expect(offsets).to_have_value("[1.5]")
    offsets.fill("[0.1,")
    err = page.locator("[data-field='planner.offsets'] .field-error")
    expect(err).to_be_visible()
    expect(err).to_contain_text("not valid JSON")
    assert json.loads(page.input_value("#scenario-json"))["planner"]["offsets"] == [1.5]  # left as it was
    assert page.errors == []
