"""A chase as ONE self-contained HTML page: inline script drawing on a canvas, the result document
embedded as JSON, play/pause and a slider over the iterations.

No external reference of any kind (no scripts, fonts, stylesheets or images fetched, no URL in
the page), so the file can be mailed, archived, or opened offline. The page draws the same scene
as ``clients.render`` with the same colours.
"""

from __future__ import annotations

import html
import json
from typing import Any

from clients.colours import COLOURS

# JSON placed inside <script type="application/json">: "<", ">" and "&" can only occur inside
# JSON strings, where \\u escapes mean the same, so "</script>" in a scenario name cannot end
# the block; "/" becomes "\\/" so that no URL-looking text (a name with "https://") survives.
_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "/": "\\/", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def _embed(doc: Any) -> str:
    text = json.dumps(doc, allow_nan=False, separators=(",", ":"), ensure_ascii=False)
    return "".join(_ESCAPES.get(ch, ch) for ch in text)


def _text(s: str) -> str:
    """Text for the page's own markup (the title): HTML-escaped, slashes too (see _ESCAPES)."""
    return html.escape(s).replace("/", "&#47;")


def html_document(result: dict[str, Any], *, iteration: int | None = None, duration_s: float | None = None) -> str:
    """The page for a checked result document. ``iteration``: where the slider starts (default
    the last); ``duration_s``: how long a full replay takes (default about 8 s, at most 120 ms
    and at least 16 ms an iteration)."""
    n = int(result["iterations"])
    start = n if iteration is None else int(iteration)
    name = str(result.get("scenario", {}).get("name", "unnamed"))
    opts = {"start": start, "duration_s": duration_s, "colours": COLOURS}
    return (
        _PAGE.replace("@@TITLE@@", _text(f"pathchase: {name}"))
        .replace("@@MAX@@", str(n))
        .replace("@@START@@", str(start))
        .replace("@@OPTIONS@@", _embed(opts))
        .replace("@@DATA@@", _embed(result))
    )


_PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="pathchase render">
<title>@@TITLE@@</title>
<style>
  body { font: 14px/1.4 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 16px; color: #222; background: #fff; }
  h1 { font-size: 18px; margin: 0 0 8px; }
  .wrap { display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }
  canvas { border: 1px solid #ccc; max-width: 100%; height: auto; background: #fff; }
  aside { min-width: 220px; }
  ul.legend { list-style: none; padding: 0; margin: 0 0 12px; }
  ul.legend li { margin: 3px 0; display: flex; align-items: center; gap: 8px; }
  .sw { display: inline-block; width: 22px; height: 12px; position: relative; flex: none; }
  table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
  td, th { padding: 2px 8px 2px 0; text-align: right; }
  td:first-child, th:first-child { text-align: left; }
  .controls { display: flex; align-items: center; gap: 10px; margin-top: 10px; max-width: 760px; }
  .controls input[type=range] { flex: 1; }
  button { font: inherit; min-width: 70px; }
  output { font-variant-numeric: tabular-nums; min-width: 130px; }
  .note { color: #666; font-size: 12px; }
</style>
</head>
<body>
<h1 id="title"></h1>
<div class="wrap">
  <div>
    <canvas id="room" width="720" height="720" aria-label="the chase at the selected iteration"></canvas>
    <div class="controls">
      <button id="play" type="button" aria-label="play or pause">Play</button>
      <input id="slider" type="range" min="0" max="@@MAX@@" step="1" value="@@START@@" aria-label="iteration">
      <output id="label" for="slider"></output>
    </div>
    <div class="note">space: play/pause, arrow keys: step</div>
  </div>
  <aside>
    <ul class="legend" id="legend"></ul>
    <div id="outcome"></div>
    <table id="metrics"></table>
  </aside>
</div>
<script type="application/json" id="pathchase-options">@@OPTIONS@@</script>
<script type="application/json" id="pathchase-result">@@DATA@@</script>
<script>
(function () {
  "use strict";
  var R = JSON.parse(document.getElementById("pathchase-result").textContent);
  var O = JSON.parse(document.getElementById("pathchase-options").textContent);
  var C = O.colours, S = R.scenario, room = S.room, N = R.iterations;
  var statics = S.static_obstacles || [], dyns = S.dynamic_obstacles || [];
  var offs = R.dynamic_obstacle_offsets || [], T = R.trajectories.target, H = R.trajectories.chaser;
  var cap = R.capture_iteration;

  var canvas = document.getElementById("room"), ctx = canvas.getContext("2d");
  var slider = document.getElementById("slider"), label = document.getElementById("label");
  var playBtn = document.getElementById("play");
  var W = room.xmax - room.xmin, Hh = room.ymax - room.ymin;
  var pad = 0.03 * Math.max(W, Hh);
  var cssW = 720, scale = cssW / (W + 2 * pad), cssH = Math.round((Hh + 2 * pad) * scale);
  if (cssH > 720) { scale = 720 / (Hh + 2 * pad); cssW = Math.round((W + 2 * pad) * scale); cssH = 720; }
  var dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(cssW * dpr); canvas.height = Math.round(cssH * dpr);
  canvas.style.width = cssW + "px";
  ctx.scale(dpr, dpr);
  function X(x) { return (x - room.xmin + pad) * scale; }
  function Y(y) { return cssH - (y - room.ymin + pad) * scale; }

  function centroid(s) {
    if (s.type === "circle") return s.center;
    if (s.type === "rectangle") return [(s.min[0] + s.max[0]) / 2, (s.min[1] + s.max[1]) / 2];
    var p = s.points, a = 0, cx = 0, cy = 0, i, j, c;
    for (i = 0; i < p.length; i++) {
      j = (i + 1) % p.length; c = p[i][0] * p[j][1] - p[j][0] * p[i][1];
      a += c; cx += (p[i][0] + p[j][0]) * c; cy += (p[i][1] + p[j][1]) * c;
    }
    if (Math.abs(a) < 1e-12) {
      cx = 0; cy = 0; for (i = 0; i < p.length; i++) { cx += p[i][0]; cy += p[i][1]; }
      return [cx / p.length, cy / p.length];
    }
    return [cx / (3 * a), cy / (3 * a)];
  }
  var refs = dyns.map(function (d) { return centroid(d.shape); });

  function shapePath(s, dx, dy) {
    ctx.beginPath();
    if (s.type === "circle") {
      ctx.arc(X(s.center[0] + dx), Y(s.center[1] + dy), s.radius * scale, 0, 2 * Math.PI);
    } else {
      var p = s.type === "rectangle"
        ? [[s.min[0], s.min[1]], [s.max[0], s.min[1]], [s.max[0], s.max[1]], [s.min[0], s.max[1]]]
        : s.points;
      ctx.moveTo(X(p[0][0] + dx), Y(p[0][1] + dy));
      for (var i = 1; i < p.length; i++) ctx.lineTo(X(p[i][0] + dx), Y(p[i][1] + dy));
    }
    ctx.closePath();
  }
  function polyline(pts, k, colour, width, dash, ox, oy) {
    if (k < 1) return;
    ctx.save(); ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineJoin = "round"; ctx.lineCap = "round";
    ctx.setLineDash(dash || []);
    ctx.beginPath(); ctx.moveTo(X(pts[0][0] + (ox || 0)), Y(pts[0][1] + (oy || 0)));
    for (var i = 1; i <= k; i++) ctx.lineTo(X(pts[i][0] + (ox || 0)), Y(pts[i][1] + (oy || 0)));
    ctx.stroke(); ctx.restore();
  }
  function marker(kind, x, y, size, fill, edge, edgeWidth) {
    var px = X(x), py = Y(y), r = size / 2, i, a;
    ctx.save(); ctx.beginPath();
    if (kind === "square") { ctx.rect(px - r, py - r, size, size); }
    else if (kind === "star") {
      for (i = 0; i < 10; i++) {
        a = -Math.PI / 2 + i * Math.PI / 5; var rr = i % 2 ? r * 0.45 : r;
        if (i === 0) ctx.moveTo(px + rr * Math.cos(a), py + rr * Math.sin(a)); else ctx.lineTo(px + rr * Math.cos(a), py + rr * Math.sin(a));
      }
      ctx.closePath();
    } else { ctx.arc(px, py, r, 0, 2 * Math.PI); }
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    if (edge) { ctx.strokeStyle = edge; ctx.lineWidth = edgeWidth || 1; ctx.stroke(); }
    ctx.restore();
  }

  function draw(k) {
    ctx.clearRect(0, 0, cssW, cssH);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, cssW, cssH);
    ctx.strokeStyle = C.room; ctx.lineWidth = 1.5; ctx.strokeRect(X(room.xmin), Y(room.ymax), W * scale, Hh * scale);
    var j;
    for (j = 0; j < dyns.length; j++) {  // tracks: the reference point over the offsets
      polyline(offs[j], k, C.dynamic, 1, [5, 4], refs[j][0], refs[j][1]);
    }
    ctx.lineWidth = 0.8; ctx.strokeStyle = "#000"; ctx.fillStyle = C.static;
    statics.forEach(function (s) { shapePath(s, 0, 0); ctx.fill(); ctx.stroke(); });
    ctx.fillStyle = C.dynamic; ctx.strokeStyle = "#00553d";
    for (j = 0; j < dyns.length; j++) { shapePath(dyns[j].shape, offs[j][k][0], offs[j][k][1]); ctx.fill(); ctx.stroke(); }
    polyline(T, k, C.target, 2.2);
    polyline(H, k, C.chaser, 2.2);
    marker("square", T[0][0], T[0][1], 9, "#fff", C.target, 2);
    marker("square", H[0][0], H[0][1], 9, "#fff", C.chaser, 2);
    marker("star", S.target.goal[0], S.target.goal[1], 16, C.goal, "#000", 0.7);
    marker("circle", T[k][0], T[k][1], 10, C.target, "#000", 0.7);
    marker("circle", H[k][0], H[k][1], 10, C.chaser, "#000", 0.7);
    if (cap !== null && cap !== undefined && k >= cap) {
      marker("circle", (T[cap][0] + H[cap][0]) / 2, (T[cap][1] + H[cap][1]) / 2, 20, null, C.capture, 2);
    }
    label.textContent = "iteration " + k + " of " + N;
  }

  // Legend and metrics, built as text (never as markup from the data).
  function swatch(kind, colour) {
    var s = document.createElement("span"); s.className = "sw";
    if (kind === "line") { s.style.height = "0"; s.style.borderTop = "3px solid " + colour; }
    else if (kind === "dash") { s.style.height = "0"; s.style.borderTop = "2px dashed " + colour; }
    else if (kind === "fill") { s.style.background = colour; s.style.border = "1px solid #000"; }
    else if (kind === "square") { s.style.width = "10px"; s.style.height = "10px"; s.style.border = "2px solid #000"; s.style.background = "#fff"; }
    else if (kind === "ring") { s.style.width = "14px"; s.style.height = "14px"; s.style.border = "2px solid " + colour; s.style.borderRadius = "50%"; }
    else if (kind === "star") { s.textContent = "\u2605"; s.style.color = colour; s.style.fontSize = "18px"; s.style.lineHeight = "12px"; s.style.textAlign = "center"; }
    return s;
  }
  var legend = document.getElementById("legend");
  var items = [["line", C.target, "target (robot 1)"], ["line", C.chaser, "chaser (robot 2)"],
               ["square", "#000", "starts"], ["star", C.goal, "target's goal"]];
  if (cap !== null && cap !== undefined) items.push(["ring", C.capture, "capture point"]);
  if (statics.length) items.push(["fill", C.static, "static obstacle"]);
  if (dyns.length) { items.push(["fill", C.dynamic, "moving obstacle"]); items.push(["dash", C.dynamic, "its track"]); }
  items.forEach(function (it) {
    var li = document.createElement("li"); li.appendChild(swatch(it[0], it[1]));
    li.appendChild(document.createTextNode(it[2])); legend.appendChild(li);
  });
  document.getElementById("title").textContent = "pathchase: " + (S.name || "unnamed");
  document.getElementById("outcome").textContent = R.outcome === "captured"
    ? "captured at iteration " + cap : R.outcome + " after " + N + " iterations" + (R.error ? ": " + R.error : "");
  var table = document.getElementById("metrics");
  function row(cells, head) {
    var tr = document.createElement("tr");
    cells.forEach(function (c) { var td = document.createElement(head ? "th" : "td"); td.textContent = c; tr.appendChild(td); });
    table.appendChild(tr);
  }
  function fmt(v, d) { return typeof v === "number" ? v.toFixed(d) : "-"; }
  var M = R.metrics || {}, mc = M.chaser || {}, mt = M.target || {};
  row(["", "chaser", "target"], true);
  row(["path length", fmt(mc.path_length, 1), fmt(mt.path_length, 1)]);
  row(["min clearance", fmt(mc.min_clearance, 2), fmt(mt.min_clearance, 2)]);
  row(["collisions", fmt(mc.collisions, 0), fmt(mt.collisions, 0)]);

  // Replay: a fixed time per iteration, advanced from the animation clock.
  var msPer = O.duration_s ? (1000 * O.duration_s) / Math.max(N, 1) : Math.min(120, Math.max(16, 8000 / Math.max(N, 1)));
  var k = Math.min(N, Math.max(0, O.start | 0)), playing = false, last = null, acc = 0;
  function setK(v) { k = Math.min(N, Math.max(0, v)); slider.value = String(k); draw(k); }
  function tick(t) {
    if (!playing) return;
    if (last !== null) acc += t - last;
    last = t;
    while (acc >= msPer && k < N) { acc -= msPer; k++; }
    setK(k);
    if (k >= N) { pause(); return; }
    window.requestAnimationFrame(tick);
  }
  function play() {
    if (k >= N) setK(0);
    playing = true; last = null; acc = 0; playBtn.textContent = "Pause";
    window.requestAnimationFrame(tick);
  }
  function pause() { playing = false; playBtn.textContent = "Play"; }
  playBtn.addEventListener("click", function () { if (playing) pause(); else play(); });
  slider.addEventListener("input", function () { pause(); setK(parseInt(slider.value, 10)); });
  document.addEventListener("keydown", function (e) {
    if (e.target === slider && e.key !== " ") return;  // the slider handles its own arrows
    if (e.key === " ") { e.preventDefault(); if (playing) pause(); else play(); }
    else if (e.key === "ArrowRight") { pause(); setK(k + 1); }
    else if (e.key === "ArrowLeft") { pause(); setK(k - 1); }
  });
  setK(k);
})();
</script>
</body>
</html>
"""
