// The Sweeps tab (spec §10): the service's sweeps (GET v1/sweeps), refreshed every 2 s while
// the page is visible; the chosen sweep's progress, its rows (GET v1/sweeps/{id}/rows) and a
// plot of a metric against a grid parameter with its 95 % confidence band, one line per value
// of the other group fields (e.g. per planner). Drawn as SVG built with DOM calls: no inline
// style or script, so the page's strict CSP holds.

const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);
const SVG = "http://www.w3.org/2000/svg";
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];
// metric → [the mean's field, its interval's field]
export const METRICS = {
  "capture ratio": ["mean_capture_ratio", "capture_ratio_ci95"],
  "path ratio": ["mean_path_ratio", "path_ratio_ci95"],
  "success rate": ["success_rate", "success_rate_ci95"],
};

function el(tag, attrs = {}, text) {
  const e = tag === "svg" || ["line", "polyline", "polygon", "text", "circle", "g"].includes(tag)
    ? document.createElementNS(SVG, tag) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

function fmt(v) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(3);
  return String(v);
}

/** Series of (x, mean, lo, hi) per combination of the group fields other than `param`. */
export function series(rows, param, metric) {
  const [meanKey, ciKey] = METRICS[metric];
  const out = new Map();
  for (const r of rows) {
    const x = r.group[param];
    if (typeof x !== "number" || r[meanKey] === null || r[meanKey] === undefined) continue;
    const rest = Object.entries(r.group).filter(([k]) => k !== param).map(([k, v]) => `${k}=${v}`).join(", ");
    if (!out.has(rest)) out.set(rest, []);
    const ci = r[ciKey] || [r[meanKey], r[meanKey]];
    out.get(rest).push({ x, y: r[meanKey], lo: ci[0], hi: ci[1] });
  }
  for (const pts of out.values()) pts.sort((a, b) => a.x - b.x);
  return out;
}

export class SweepsList {
  constructor(api, root, { onError }) {
    this.api = api;
    this.root = root;
    this.body = root.querySelector("#sweeps-body");
    this.note = root.querySelector("#sweeps-note");
    this.detail = root.querySelector("#sweep-detail");
    this.metric = root.querySelector("#sweep-metric");
    this.param = root.querySelector("#sweep-param");
    this.plot = root.querySelector("#sweep-plot");
    this.onError = onError;
    this.current = null;
    this.rows = [];
    this.timer = null;
    this.busy = false;
    for (const m of Object.keys(METRICS)) this.metric.append(el("option", { value: m }, m));
    this.metric.addEventListener("change", () => this.draw());
    this.param.addEventListener("change", () => this.draw());
    root.querySelector("#sweeps-refresh").addEventListener("click", () => this.refresh());
  }

  start() {
    this.refresh();
    clearInterval(this.timer);
    this.timer = setInterval(() => { if (!document.hidden) this.refresh(); }, 2000);
  }

  async refresh() {
    if (this.busy) return;
    this.busy = true;
    try {
      const page = await this.api.sweeps(50, 0);
      this.render(page);
      const cur = page.sweeps.find((s) => s.id === this.current);
      if (cur) await this.show(cur);
    } catch (err) {
      this.note.textContent = `sweeps: ${err.message}`;
    } finally { this.busy = false; }
  }

  render(page) {
    this.note.textContent = page.total ? `${page.total} sweep(s)` : "no sweeps yet (POST v1/sweeps, or pathchase sweep SPEC.json)";
    const trs = page.sweeps.map((s) => {
      const tr = el("tr", { "data-id": s.id });
      if (s.id === this.current) tr.classList.add("current");
      const name = el("td");
      const open = el("button", { type: "button", class: "linkish", title: `open sweep ${s.id}` }, s.name || s.id.slice(0, 8));
      open.addEventListener("click", () => this.open(s.id));
      name.append(open);
      const p = s.progress;
      const bar = el("progress", { max: Math.max(p.total, 1), value: p.done + p.failed, "aria-label": `${p.done + p.failed} of ${p.total} runs` });
      const status = el("td", {}, `${s.status} · ${p.done}/${p.total}${p.failed ? ` (${p.failed} failed)` : ""} `);
      status.append(bar);
      tr.append(name, status);
      return tr;
    });
    this.body.replaceChildren(...trs);
  }

  async open(id) {
    this.current = id;
    for (const tr of this.body.rows) tr.classList.toggle("current", tr.dataset.id === id);
    try {
      await this.show(await this.api.sweep(id));
    } catch (err) { this.onError(err); }
  }

  async show(sweep) {
    this.detail.hidden = false;
    const p = sweep.progress;
    this.root.querySelector("#sweep-title").textContent = `${sweep.name} — ${sweep.status}`;
    const bar = this.root.querySelector("#sweep-progress");
    bar.max = Math.max(p.total, 1);
    bar.value = p.done + p.failed;
    this.root.querySelector("#sweep-progress-text").textContent =
      `${p.done} done, ${p.failed} failed, ${p.total} runs in ${sweep.batches} batches`;
    if (this.shown === `${sweep.id}:${p.done}:${p.failed}` && TERMINAL.has(sweep.status)) return;
    this.shown = `${sweep.id}:${p.done}:${p.failed}`;
    this.rows = await this.api.sweepRows(sweep.id);
    this.table(sweep.group_keys || []);
    const numeric = (sweep.group_keys || []).filter((k) => this.rows.some((r) => typeof r.group[k] === "number"));
    const before = this.param.value;
    this.param.replaceChildren(...numeric.map((k) => el("option", { value: k }, k)));
    if (numeric.includes(before)) this.param.value = before;
    this.draw();
  }

  table(keys) {
    const head = this.root.querySelector("#sweep-rows-head");
    const cols = [...keys, "runs", "success", "capture ratio (95 % CI)", "path ratio (95 % CI)"];
    head.replaceChildren(el("tr", {}));
    head.firstChild.append(...cols.map((c) => el("th", { scope: "col" }, c)));
    const ci = (m, c) => (m === null || m === undefined ? "–" : `${fmt(m)}${c ? ` [${fmt(c[0])}, ${fmt(c[1])}]` : ""}`);
    const trs = this.rows.map((r) => {
      const tr = el("tr");
      for (const k of keys) tr.append(el("td", {}, fmt(r.group[k])));
      tr.append(el("td", {}, fmt(r.runs)), el("td", {}, fmt(r.success_rate)),
        el("td", {}, ci(r.mean_capture_ratio, r.capture_ratio_ci95)), el("td", {}, ci(r.mean_path_ratio, r.path_ratio_ci95)));
      return tr;
    });
    this.root.querySelector("#sweep-rows-body").replaceChildren(...trs);
  }

  draw() {
    const svg = this.plot;
    const note = this.root.querySelector("#sweep-plot-note");
    svg.replaceChildren();
    const param = this.param.value;
    if (!param) { note.textContent = "No numeric grid parameter to plot against (add a grid to the sweep)."; return; }
    const data = series(this.rows, param, this.metric.value);
    const pts = [...data.values()].flat();
    if (!pts.length) { note.textContent = `No ${this.metric.value} values yet.`; return; }
    note.textContent = `${this.metric.value} (mean, band: 95 % bootstrap interval) against ${param}`;
    const W = 360, H = 220, L = 44, R = 10, T = 10, B = 30;
    const xs = pts.map((q) => q.x), ys = pts.flatMap((q) => [q.lo, q.hi]);
    let [x0, x1] = [Math.min(...xs), Math.max(...xs)];
    let [y0, y1] = [Math.min(...ys), Math.max(...ys)];
    if (x0 === x1) { x0 -= 1; x1 += 1; }
    if (y0 === y1) { y0 -= 0.5; y1 += 0.5; }
    const sx = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - R);
    const sy = (y) => H - B - ((y - y0) / (y1 - y0)) * (H - T - B);
    svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
    svg.append(el("line", { x1: L, y1: H - B, x2: W - R, y2: H - B, stroke: "#888" }),
      el("line", { x1: L, y1: T, x2: L, y2: H - B, stroke: "#888" }),
      el("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle", "font-size": 11 }, param),
      el("text", { x: 4, y: T + 8, "font-size": 10 }, fmt(y1)), el("text", { x: 4, y: H - B, "font-size": 10 }, fmt(y0)),
      el("text", { x: L, y: H - B + 12, "font-size": 10 }, fmt(x0)),
      el("text", { x: W - R, y: H - B + 12, "font-size": 10, "text-anchor": "end" }, fmt(x1)));
    let i = 0;
    for (const [name, line] of data) {
      const colour = COLOURS[i++ % COLOURS.length];
      const band = [...line.map((q) => `${sx(q.x)},${sy(q.hi)}`), ...line.slice().reverse().map((q) => `${sx(q.x)},${sy(q.lo)}`)];
      const g = el("g", { class: "series", "data-series": name });
      g.append(el("polygon", { points: band.join(" "), fill: colour, "fill-opacity": 0.18, stroke: "none", class: "band" }),
        el("polyline", { points: line.map((q) => `${sx(q.x)},${sy(q.y)}`).join(" "), fill: "none", stroke: colour, "stroke-width": 2, class: "mean" }));
      for (const q of line) g.append(el("circle", { cx: sx(q.x), cy: sy(q.y), r: 3, fill: colour }));
      g.append(el("text", { x: W - R, y: T + 12 * i, "text-anchor": "end", "font-size": 10, fill: colour }, name || "all"));
      svg.append(g);
    }
  }
}
