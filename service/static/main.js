// The viewer's entry point: wires the composer, the jobs list, the live stream and the player.

import { Api, ApiError, errorText } from "./api.js";
import { Composer } from "./compose.js";
import { safeName, save } from "./download.js";
import { JobsList } from "./jobs.js";
import { SweepView, SweepsList } from "./sweeps.js";
import { COLOURS, Scene, modeLabel } from "./scene.js";
import { Track, drawable } from "./track.js";

const $ = (id) => document.getElementById(id);
const BASE_RATE = 30;            // iterations per second at 1×
const KNOWN = "pathchase.scenarios";  // localStorage: scenarios of the jobs this browser submitted
const KNOWN_MAX = 20;
const KNOWN_MAX_CHARS = 1_000_000;

const api = new Api();
const scene = new Scene($("view"));
const state = {
  session: null,      // the job on screen: {id, track, stop, record, end, times}
  preview: null,      // Track of the composed scenario
  track: null,        // what is drawn
  k: 0,
  follow: false,      // live: stay on the newest iteration
  playing: false,
  speed: 1,
  last: null,
  acc: 0,
  pending: false,
  view: "chase",      // the main panel: "chase" (the stage) or "sweep" (a sweep's results)
  sweepRun: null,     // the sweep run replayed on the stage: {sweep, run}
};

// ---------------------------------------------------------------- messages

function banner(message) {
  $("banner-text").textContent = message;
  $("banner").hidden = false;
}
$("banner-close").addEventListener("click", () => { $("banner").hidden = true; });

function reportError(err) {
  if (err && err.name === "AbortError") return;
  if (err instanceof ApiError && err.status === 401) return;  // onUnauthorized says it
  banner(err instanceof ApiError ? err.message : `error: ${err && err.message ? err.message : err}`);
}

api.onUnauthorized = () => {
  banner(api.token ? "The service refused the API token: check it (top right)." : "This service needs an API token: enter it at the top right.");
  $("token").classList.add("needed");
  $("token").focus();
};

function setStatus(text, status = "none", outcome = "") {
  const el = $("run-status");
  el.textContent = text;
  el.dataset.status = status;
  el.dataset.outcome = outcome;
  delete el.dataset.run;
}

// ---------------------------------------------------------------- scenarios known to this browser

function knownScenarios() {
  try { return JSON.parse(localStorage.getItem(KNOWN) || "{}"); } catch { return {}; }
}

function remember(id, doc) {
  const text = JSON.stringify(doc);
  if (text.length > KNOWN_MAX_CHARS) return;
  const all = knownScenarios();
  all[id] = { t: Date.now(), doc };
  const ids = Object.keys(all).sort((a, b) => all[b].t - all[a].t);
  for (const old of ids.slice(KNOWN_MAX)) delete all[old];
  try { localStorage.setItem(KNOWN, JSON.stringify(all)); } catch { /* full or disabled */ }
}

function recall(id) {
  const e = knownScenarios()[id];
  return e ? e.doc : null;
}

// ---------------------------------------------------------------- drawing and the info panel

function fmt(v, d = 1) { return typeof v === "number" && Number.isFinite(v) ? v.toFixed(d) : "—"; }

function setTrack(track, { k = 0, follow = false } = {}) {
  state.track = track;
  scene.setTrack(track && track.scenario ? track : null);
  state.follow = follow;
  state.k = k;
  fit();
  render();
}

function fit() {
  const box = $("canvas-box");
  const wide = window.matchMedia("(min-width: 761px)").matches;
  const w = box.clientWidth;
  const h = wide && box.clientHeight > 120 ? box.clientHeight : Math.max(220, Math.min(w, window.innerHeight * 0.7));
  scene.fit(Math.max(100, w - 2), Math.max(100, h - 2));
}

function schedule() {
  if (state.pending) return;
  state.pending = true;
  requestAnimationFrame(() => { state.pending = false; render(); });
}

function render() {
  const t = state.track;
  const n = t ? t.n : 0;
  if (state.follow) state.k = n;
  state.k = Math.max(0, Math.min(state.k, n));
  const k = state.k;
  let readings = null;
  try { readings = scene.draw(k); } catch (err) { console.warn("cannot draw iteration", k, err); }

  const slider = $("slider");
  slider.max = String(n);
  slider.value = String(k);
  slider.disabled = !t || n === 0;
  $("play").disabled = !t || n === 0;
  $("frame-label").textContent = `${k} / ${n}`;
  $("dl-png").disabled = !t || !t.scenario;
  $("dl-json").disabled = !t || !t.final;
  const s = state.session;
  $("live").hidden = !s || !t || !!t.final || !!s.end;
  $("live").setAttribute("aria-pressed", String(state.follow));
  $("view").dataset.iteration = String(k);

  const max = t ? (t.final ? t.n : t.maxIterations) : 1;
  $("progress").max = Math.max(1, max);
  $("progress").value = t ? (t.final ? t.n : n) : 0;
  $("progress-text").textContent = t ? `${n} / ${max}` : "";

  if (!t || !t.target[k]) {
    for (const id of ["now-iteration", "now-chaser-mode", "now-target-mode", "now-distance", "now-paths", "now-sensors"]) $(id).textContent = "—";
    $("readout").textContent = "";
    return;
  }
  const T = t.target[k], H = t.chaser[k];
  $("now-iteration").textContent = `${k} of ${t.final ? t.n : max}`;
  for (const who of ["chaser", "target"]) {
    const m = k > 0 ? t.modes[who][k] : null;
    const el = $(`now-${who}-mode`);
    el.textContent = modeLabel(m);
    el.dataset.mode = m || "";
  }
  $("now-distance").textContent = fmt(Math.hypot(T[0] - H[0], T[1] - H[1]), 2);
  $("now-paths").textContent = `chaser ${fmt(t.pathLength("chaser", k))} · target ${fmt(t.pathLength("target", k))}`;
  if (readings) {
    const firing = readings.filter((r) => r.hit).length;
    const near = Math.min(...readings.map((r) => r.range));
    $("now-sensors").textContent = `${firing} of ${readings.length} see an obstacle${firing ? ` (nearest ${fmt(near, 2)})` : ""}`;
  } else $("now-sensors").textContent = scene.options.sensors ? "—" : "hidden";
  $("readout").textContent = `iteration ${k}: target (${fmt(T[0], 2)}, ${fmt(T[1], 2)}), chaser (${fmt(H[0], 2)}, ${fmt(H[1], 2)})`;
  $("readout").dataset.k = String(k);
}

function showResult(result) {
  const box = $("result-box");
  if (!result) { box.hidden = true; return; }
  box.hidden = false;
  const outcome = result.outcome === "captured" ? `captured at iteration ${result.capture_iteration}` : result.outcome;
  $("result-outcome").textContent = outcome + (result.error ? ` (${result.error})` : "");
  $("result-iterations").textContent = String(result.iterations);
  $("result-elapsed").textContent = typeof result.elapsed_s === "number" ? `, ${fmt(result.elapsed_s, 2)} s of planning` : "";
  const m = result.metrics || {}, c = m.chaser || {}, t = m.target || {};
  const rows = [
    ["path length", fmt(c.path_length), fmt(t.path_length)],
    ["smoothness (°)", fmt(c.smoothness_deg), fmt(t.smoothness_deg)],
    ["min clearance", fmt(c.min_clearance, 2), fmt(t.min_clearance, 2)],
    ["collisions", String(c.collisions ?? "—"), String(t.collisions ?? "—")],
  ];
  const track = state.track;
  if (track && track.final === result) {
    const counts = track.modeCounts("chaser", track.n);
    rows.push(["in ODA (wall following)", "", ""]);
    rows[rows.length - 1][1] = `${counts.oda || 0} it.`;
    const tc = track.modeCounts("target", track.n);
    rows[rows.length - 1][2] = `${tc.oda || 0} it.`;
  }
  $("metrics-body").replaceChildren(...rows.map((r) => {
    const tr = document.createElement("tr");
    r.forEach((v, i) => { const td = document.createElement(i ? "td" : "th"); if (!i) td.scope = "row"; td.textContent = v; tr.append(td); });
    return tr;
  }));
}

function resultStatus(result) {
  if (result.outcome === "captured") return `Captured at iteration ${result.capture_iteration}.`;
  if (result.outcome === "timeout") return `Timeout: no capture in ${result.iterations} iterations.`;
  return `The planner failed after ${result.iterations} iterations${result.error ? `: ${result.error}` : ""}.`;
}

// ---------------------------------------------------------------- jobs: live and replay

function closeSession() {
  const s = state.session;
  if (s && s.stop) s.stop();
  state.session = null;
  pause();
}

async function openJob(id, scenario = null) {
  closeSession();
  leaveSweepRun();
  setView("chase");
  const s = { id, track: null, stop: null, record: null, end: null, times: [] };
  state.session = s;
  jobs.setCurrent(id);
  $("show-preview").hidden = false;
  showResult(null);
  try { history.replaceState(null, "", `?job=${id}`); } catch { /* file: or sandboxed */ }
  setStatus(`Opening job ${id.slice(0, 8)}…`, "opening");
  let rec;
  try { rec = await api.job(id); } catch (err) {
    if (state.session !== s) return;
    setStatus(err.status === 404 ? `No job ${id}.` : `Cannot open job ${id.slice(0, 8)}: ${err.message}`, "error");
    reportError(err);
    return;
  }
  if (state.session !== s) return;
  s.record = rec;
  if (rec.status === "succeeded") { await loadResult(s); return; }
  const doc = scenario || recall(id);
  const sc = doc ? drawable(doc) : null;
  s.track = new Track(sc);
  s.track.maxIterations = rec.progress ? rec.progress.max_iterations : s.track.maxIterations;
  setTrack(s.track, { follow: true });
  liveStatus(s);
  if (!sc) banner("This job was submitted elsewhere: its scenario is not known here, so the room is drawn once the result is in.");
  s.stop = api.follow(id, {
    onProgress(ev) {
      if (state.session !== s) return;
      if (!s.track.scenario && s.track.n === 0) { s.track.target = [ev.target]; s.track.chaser = [ev.chaser]; s.track.offsets = [ev.offsets || []]; }
      if (s.track.push(ev)) {
        s.times.push(performance.now());
        if (s.times.length > 60) s.times.shift();
        s.record.status = "running";
        liveStatus(s);
        schedule();
      }
    },
    async onEnd(end) {
      if (state.session !== s) return;
      s.end = end;
      s.stop = null;
      if (end.status === "succeeded") { await loadResult(s); return; }
      const what = end.status === "cancelled" ? "Cancelled" : end.status === "failed" ? "The job failed" : `Job ${end.status}`;
      setStatus(`${what} at iteration ${end.iterations}${end.error ? `: ${end.error}` : "."}`, end.status);
      state.follow = false;
      schedule();
      jobs.refresh();
    },
    onError(err) {
      if (state.session !== s) return;
      setStatus(`The event stream stopped: ${err.message}`, "error");
      reportError(err);
    },
    onRetry() { if (state.session === s) setStatus(`Reconnecting to job ${id.slice(0, 8)}…`, "running"); },
  });
}

function liveStatus(s) {
  const t = s.track;
  const st = s.record.status;
  if (st === "queued" && t.n === 0) setStatus(`Queued: job ${s.id.slice(0, 8)} waits for a worker.`, "queued");
  else setStatus(`Running: iteration ${t.n} of ${t.maxIterations}.`, "running");
  const times = s.times;
  if (times.length > 1) {
    const dt = (times[times.length - 1] - times[0]) / 1000;
    $("now-rate").textContent = dt > 0 ? `${fmt((times.length - 1) / dt, 0)} it/s` : "—";
  }
}

async function loadResult(s) {
  let result;
  try { result = await api.result(s.id); } catch (err) {
    if (state.session !== s) return;
    setStatus(`Cannot load the result: ${err.message}`, "error");
    reportError(err);
    return;
  }
  if (state.session !== s) return;
  const wasFollowing = state.follow || !s.track;
  const k = state.k;
  s.track = Track.fromResult(result);
  setTrack(s.track, { k: wasFollowing ? s.track.n : k });
  setStatus(resultStatus(result), "succeeded", result.outcome);
  showResult(result);
  $("now-rate").textContent = typeof result.elapsed_s === "number" && result.elapsed_s > 0 ? `${fmt(result.iterations / result.elapsed_s, 0)} it/s` : "—";
  jobs.refresh();
}

async function submit(doc, text) {
  const run = $("run");
  run.disabled = true;
  setStatus("Submitting…", "submitting");
  let rec;
  try {
    rec = await api.submit(text);
  } catch (err) {
    if (err instanceof ApiError && err.status === 422) {
      composer.showErrors(err.items);
      setStatus(`Not submitted: ${err.items.map(errorText).join("; ")}`, "invalid");
    } else {
      setStatus(`Not submitted: ${err.message}`, "error");
      reportError(err);
    }
    return;
  } finally { run.disabled = false; }
  remember(rec.id, doc);
  jobs.refresh();
  openJob(rec.id, doc);
}

// ---------------------------------------------------------------- sweeps: results and their runs

function setView(view) {
  state.view = view;
  $("layout").dataset.view = view;
  $("sweep-view").hidden = view !== "sweep";
  if (view === "sweep") { pause(); sweepView.draw(); } else { fit(); render(); }
}

async function openSweep(id) {
  leaveSweepRun();
  sweeps.setCurrent(id);
  setView("sweep");
  try { history.replaceState(null, "", `?sweep=${id}`); } catch { /* file: or sandboxed */ }
  await sweepView.open(id);
}

function leaveSweepRun() {
  state.sweepRun = null;
  $("sweep-back").hidden = true;
}

function runLabel(sweep, run) {
  const g = run.group ? Object.entries(run.group).filter(([k]) => k !== "scenarios").map(([k, v]) => `${k} ${v}`).join(", ") : "";
  return `Run ${run.index} of ${sweep.name}${run.scenario ? ` (${run.scenario}, seed ${run.seed}${g ? `; ${g}` : ""})` : ""}`;
}

/** Replay one run of a sweep on the stage: its full result (recomputed by the service). */
async function openSweepRun(sweep, run) {
  closeSession();
  jobs.setCurrent(null);
  const mine = { sweep, run };
  state.sweepRun = mine;
  setView("chase");
  const back = $("sweep-back");
  back.hidden = false;
  back.textContent = `← Back to ${sweep.name}`;
  $("show-preview").hidden = false;
  showResult(null);
  setTrack(null);
  try { history.replaceState(null, "", `?sweep=${sweep.id}&run=${run.index}`); } catch { /* file: or sandboxed */ }
  setStatus(`${runLabel(sweep, run)}: loading its result…`, "opening");
  let result;
  try { result = await api.sweepRunResult(sweep.id, run.index); } catch (err) {
    if (state.sweepRun !== mine) return;
    setStatus(`Cannot open run ${run.index}: ${err.message}`, "error");
    reportError(err);
    return;
  }
  if (state.sweepRun !== mine) return;
  const track = Track.fromResult(result);
  setTrack(track, { k: track.n });
  setStatus(`${runLabel(sweep, run)}: ${resultStatus(result)}`, "succeeded", result.outcome);
  $("run-status").dataset.run = String(run.index);
  showResult(result);
  back.focus();
}

$("sweep-back").addEventListener("click", () => {
  const r = state.sweepRun;
  leaveSweepRun();
  if (!r) return;
  try { history.replaceState(null, "", `?sweep=${r.sweep.id}`); } catch { /* ignore */ }
  setView("sweep");
  const dot = document.querySelector(`#sweep-chart [data-run-index="${r.run.index}"]`);
  if (dot) dot.focus(); else $("sweep-view").focus();
});

// ---------------------------------------------------------------- playback

function play() {
  const t = state.track;
  if (!t || t.n === 0) return;
  if (state.k >= t.n) {
    if (!t.final && state.session && !state.session.end) { state.follow = true; schedule(); return; }
    state.k = 0;
  }
  state.follow = false;
  state.playing = true;
  state.last = null;
  state.acc = 0;
  $("play").textContent = "❚❚ Pause";
  $("play").setAttribute("aria-label", "pause");
  requestAnimationFrame(tick);
}

function pause() {
  state.playing = false;
  $("play").textContent = "▶ Play";
  $("play").setAttribute("aria-label", "play");
}

function tick(now) {
  if (!state.playing) return;
  const t = state.track;
  if (state.last !== null) state.acc += ((now - state.last) / 1000) * BASE_RATE * state.speed;
  state.last = now;
  const step = Math.floor(state.acc);
  if (step > 0) { state.acc -= step; state.k = Math.min(t.n, state.k + step); }
  render();
  if (state.k >= t.n) {
    pause();
    if (!t.final && state.session && !state.session.end) { state.follow = true; schedule(); }
    return;
  }
  requestAnimationFrame(tick);
}

function seek(k) {
  pause();
  state.follow = false;
  state.k = k;
  schedule();
}

function setSpeed(v) {
  state.speed = v;
  $("speed").value = String(v);
}

$("play").addEventListener("click", () => (state.playing ? pause() : play()));
$("slider").addEventListener("input", () => seek(parseInt($("slider").value, 10)));
$("speed").addEventListener("change", () => setSpeed(parseFloat($("speed").value)));
$("live").addEventListener("click", () => { pause(); state.follow = true; schedule(); });
$("opt-sensors").addEventListener("change", () => { scene.options.sensors = $("opt-sensors").checked; schedule(); });
$("opt-tracks").addEventListener("change", () => { scene.options.tracks = $("opt-tracks").checked; schedule(); });

const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];

document.addEventListener("keydown", (e) => {
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (state.view === "sweep") return;  // the player's keys act on the stage, which is not shown
  const tgt = e.target;
  const tag = tgt && tgt.tagName;
  const isRange = tag === "INPUT" && tgt.type === "range";
  if ((tag === "INPUT" && !isRange && tgt.type !== "checkbox") || tag === "TEXTAREA" || tag === "SELECT" || (tgt && tgt.isContentEditable)) return;
  if (tgt && tgt.getAttribute && tgt.getAttribute("role") === "tab") return;  // the tabs handle their own arrows
  const t = state.track;
  const n = t ? t.n : 0;
  const stepBy = e.shiftKey ? 10 : 1;
  switch (e.key) {
    case " ":
    case "k":
      if (tag === "BUTTON" || (tag === "INPUT" && tgt.type === "checkbox")) return;  // Space presses the focused control
      e.preventDefault();
      if (state.playing) pause(); else play();
      break;
    case "ArrowRight":
      if (isRange && !e.shiftKey) return;  // the slider steps itself
      e.preventDefault(); seek(Math.min(n, state.k + stepBy)); break;
    case "ArrowLeft":
      if (isRange && !e.shiftKey) return;
      e.preventDefault(); seek(Math.max(0, state.k - stepBy)); break;
    case "Home":
      e.preventDefault(); seek(0); break;
    case "End":
      e.preventDefault(); seek(n); break;
    case "+": case "=": case "]": {
      const i = SPEEDS.indexOf(state.speed); setSpeed(SPEEDS[Math.min(SPEEDS.length - 1, i + 1)]); break;
    }
    case "-": case "_": case "[": {
      const i = SPEEDS.indexOf(state.speed); setSpeed(SPEEDS[Math.max(0, i - 1)]); break;
    }
    case "l": case "L":
      if (state.session && t && !t.final) { pause(); state.follow = true; schedule(); }
      break;
    case "s": case "S":
      $("opt-sensors").checked = !$("opt-sensors").checked;
      scene.options.sensors = $("opt-sensors").checked; schedule();
      break;
    default:
  }
});

// ---------------------------------------------------------------- downloads

function baseName() {
  const t = state.track;
  const name = safeName(t && t.scenario && t.scenario.name ? t.scenario.name : "chase");
  return state.session ? `pathchase-${name}-${state.session.id.slice(0, 8)}` : `pathchase-${name}`;
}

$("dl-json").addEventListener("click", () => {
  const t = state.track;
  if (!t || !t.final) return;
  save(new Blob([JSON.stringify(t.final, null, 1)], { type: "application/json" }), `${baseName()}.json`);
});
$("dl-png").addEventListener("click", () => {
  scene.draw(state.k);
  $("view").toBlob((blob) => { if (blob) save(blob, `${baseName()}-k${state.k}.png`); }, "image/png");
});

// ---------------------------------------------------------------- legend

function swatch(draw) {
  const NS = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(NS, "svg");
  svg.setAttribute("width", "26"); svg.setAttribute("height", "16"); svg.setAttribute("viewBox", "0 0 26 16");
  svg.setAttribute("aria-hidden", "true");
  const add = (tag, attrs) => { const e = document.createElementNS(NS, tag); for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v); svg.append(e); };
  draw(add);
  return svg;
}

function buildLegend() {
  const star = "13,1 15.1,5.9 20.6,6.5 16.5,10.1 17.7,15.4 13,12.7 8.3,15.4 9.5,10.1 5.4,6.5 10.9,5.9";
  const items = [
    [(a) => { a("line", { x1: 1, y1: 8, x2: 25, y2: 8, stroke: COLOURS.target, "stroke-width": 3 }); a("circle", { cx: 20, cy: 8, r: 4.5, fill: COLOURS.target, stroke: "#000" }); }, "target (robot 1) and its trail"],
    [(a) => { a("line", { x1: 1, y1: 8, x2: 25, y2: 8, stroke: COLOURS.chaser, "stroke-width": 3 }); a("circle", { cx: 20, cy: 8, r: 4.5, fill: COLOURS.chaser, stroke: "#000" }); }, "chaser (robot 2) and its trail"],
    [(a) => { a("line", { x1: 1, y1: 8, x2: 25, y2: 8, stroke: COLOURS.chaser, "stroke-width": 3, "stroke-dasharray": "5 4" }); }, "dashed: wall following (ODA)"],
    [(a) => { a("rect", { x: 8, y: 3, width: 10, height: 10, fill: "#fff", stroke: "#000", "stroke-width": 2 }); }, "starts"],
    [(a) => { a("polygon", { points: star, fill: COLOURS.goal, stroke: "#000", "stroke-width": 0.7 }); }, "target's goal"],
    [(a) => { a("circle", { cx: 13, cy: 8, r: 6.5, fill: "none", stroke: COLOURS.capture, "stroke-width": 2 }); }, "capture"],
    [(a) => { a("rect", { x: 3, y: 2, width: 20, height: 12, fill: COLOURS.static, stroke: "#000" }); }, "static obstacle"],
    [(a) => { a("rect", { x: 3, y: 2, width: 20, height: 12, fill: COLOURS.dynamic, stroke: "#00553d" }); }, "moving obstacle"],
    [(a) => { a("line", { x1: 1, y1: 8, x2: 25, y2: 8, stroke: COLOURS.dynamic, "stroke-width": 1.5, "stroke-dasharray": "5 4" }); }, "its track"],
    [(a) => { a("line", { x1: 2, y1: 12, x2: 20, y2: 4, stroke: "#000", "stroke-width": 1.2 }); a("circle", { cx: 20, cy: 4, r: 2.2, fill: "#000" }); }, "a sensor that sees an obstacle"],
    [(a) => { a("path", { d: "M 3 14 A 12 12 0 0 1 23 14", fill: "none", stroke: "rgba(0,0,0,0.45)", "stroke-dasharray": "2 3" }); }, "sensing range"],
  ];
  $("legend").replaceChildren(...items.map(([draw, text]) => {
    const li = document.createElement("li");
    li.append(swatch(draw), document.createTextNode(text));
    return li;
  }));
}

// ---------------------------------------------------------------- tabs, token, layout

const TABS = ["compose", "jobs", "sweeps"];

function selectTab(name, focus = false) {
  for (const n of TABS) {
    const on = n === name;
    const tab = $(`tab-${n}`);
    tab.setAttribute("aria-selected", String(on));
    tab.tabIndex = on ? 0 : -1;
    $(`panel-${n}`).hidden = !on;
    if (on && focus) tab.focus();
  }
  if (name === "jobs") jobs.refresh();
  if (name === "sweeps") sweeps.refresh();
  // the main panel follows the tab: a chosen sweep's results on Sweeps, the stage elsewhere
  if (name === "sweeps" && sweepView.id && !state.sweepRun) setView("sweep");
  else if (name !== "sweeps") setView("chase");
}
for (const n of TABS) {
  $(`tab-${n}`).addEventListener("click", () => selectTab(n));
  $(`tab-${n}`).addEventListener("keydown", (e) => {
    const step = e.key === "ArrowRight" ? 1 : e.key === "ArrowLeft" ? -1 : 0;
    if (step) { e.preventDefault(); selectTab(TABS[(TABS.indexOf(n) + step + TABS.length) % TABS.length], true); }
  });
}

$("token").value = api.token;
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  api.setToken($("token").value);
  $("token").classList.remove("needed");
  $("banner").hidden = true;
  start();
});

$("show-preview").addEventListener("click", () => {
  closeSession();
  leaveSweepRun();
  jobs.setCurrent(null);
  $("show-preview").hidden = true;
  showResult(null);
  try { history.replaceState(null, "", location.pathname); } catch { /* ignore */ }
  showPreview();
});

function showPreview() {
  if (state.session || state.sweepRun) return;
  setTrack(state.preview, { k: 0 });
  setStatus(state.preview ? "The composed scenario at iteration 0: press Run." : "The scenario cannot be drawn yet (it needs a room, a target and a chaser).", "none");
}

new ResizeObserver(() => { fit(); render(); }).observe($("canvas-box"));

// ---------------------------------------------------------------- start

const composer = new Composer(api, document, {
  onChange(doc) {
    const sc = drawable(doc);
    state.preview = sc ? new Track(sc) : null;
    showPreview();
  },
  onSubmit: submit,
  onError: reportError,
});
const jobs = new JobsList(api, document, { onOpen: (id) => openJob(id), onError: reportError });
const sweepView = new SweepView(api, document, { onPick: openSweepRun, onError: reportError });
const sweeps = new SweepsList(api, document, { onOpen: (id) => openSweep(id), onError: reportError });
sweeps.onUpdate = (rec) => sweepView.update(rec);

let started = false;
async function start() {
  try {
    await composer.loadBuiltins("paper");
  } catch (err) { reportError(err); return; }
  jobs.start();
  sweeps.start();
  if (!started) {
    started = true;
    const q = new URLSearchParams(location.search);
    const id = q.get("job"), sid = q.get("sweep"), run = q.get("run");
    if (id && /^[0-9a-f]{32}$/.test(id)) openJob(id);
    else if (sid && /^[0-9a-f]{32}$/.test(sid)) {
      selectTab("sweeps");
      await openSweep(sid);
      if (run && /^[0-9]{1,9}$/.test(run) && sweepView.sweep) {
        openSweepRun(sweepView.sweep, sweepView.runs.find((r) => r.index === Number(run)) || { index: Number(run) });
      }
    }
  }
}

buildLegend();
composer.loadSchema();
start();
