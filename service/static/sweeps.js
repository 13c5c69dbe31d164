// Sweeps (spec §10). The Sweeps tab lists the service's sweeps (GET v1/sweeps, refreshed every
// 2 s while the page is visible); choosing one turns the main panel into its results
// (SweepView): the per-group chart of a metric, the metric against a numeric grid parameter
// where there is one, and the rows table with the 95 % intervals and the runs' CSV. While the
// sweep runs, its event stream (GET v1/sweeps/{id}/events) refills them as runs finish.

import { METRICS, el, fmt, groupChart, paramPlot, plannerColours } from "./chart.js";
import { safeName, save } from "./download.js";

const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);
// live: at most one re-read of rows and runs per 0.7 s, or per 0.5 ms a run held (a big sweep)
const reloadGap = (runs) => Math.max(700, 0.5 * runs);

// the table's numbers: a fixed number of decimals, so that a column lines up
function num(v, digits = 3) { return typeof v === "number" && Number.isFinite(v) ? v.toFixed(digits) : "–"; }
function range(ci) { return Array.isArray(ci) ? `${num(ci[0])}–${num(ci[1])}` : "–"; }

// The rows table's columns after the group values: [heading, sub-heading, value (sorting), text].
// A heading with sub-headings spans them; `null` sub-heading: one cell spanning both header rows.
const COLUMNS = [
  ["runs", null, (r) => r.runs, (r) => fmt(r.runs)],
  ["success", "rate", (r) => r.success_rate, (r) => num(r.success_rate)],
  ["success", "95 % CI", (r) => (r.success_rate_ci95 || [null])[0], (r) => range(r.success_rate_ci95)],
  ["capture ratio", "mean", (r) => r.mean_capture_ratio, (r) => num(r.mean_capture_ratio)],
  ["capture ratio", "95 % CI", (r) => (r.capture_ratio_ci95 || [null])[0], (r) => range(r.capture_ratio_ci95)],
  ["capture ratio", "median", (r) => r.median_capture_ratio, (r) => num(r.median_capture_ratio)],
  ["path ratio", "mean", (r) => r.mean_path_ratio, (r) => num(r.mean_path_ratio)],
  ["path ratio", "95 % CI", (r) => (r.path_ratio_ci95 || [null])[0], (r) => range(r.path_ratio_ci95)],
  ["timeouts", null, (r) => r.timeouts, (r) => fmt(r.timeouts)],
  ["collisions", null, (r) => r.collisions, (r) => fmt(r.collisions)],
  ["ms / iteration", null, (r) => r.median_iteration_ms, (r) => num(r.median_iteration_ms, 2)],
];

function compare(a, b) {
  if (typeof a === "number" && typeof b === "number") return a - b;
  return String(a).localeCompare(String(b), undefined, { numeric: true });
}

/** The main panel's view of one sweep. `onPick(sweep, run)`: a run's dot was chosen. */
export class SweepView {
  constructor(api, root, { onPick, onError }) {
    this.api = api;
    this.root = root;
    this.onPick = onPick;
    this.onError = onError;
    this.$ = (id) => root.querySelector(`#${id}`);
    this.detail = this.$("sweep-detail");
    this.metric = this.$("sweep-metric");
    this.param = this.$("sweep-param");
    this.chart = this.$("sweep-chart");
    this.chartBox = this.$("sweep-chart-box");
    this.plot = this.$("sweep-plot");
    this.id = null;
    this.sweep = null;
    this.rows = [];
    this.runs = [];
    this.sort = null;         // {col, dir}: the table's order (null: the API's)
    this.shown = null;        // the progress the rows and runs were read at
    this.loading = false;
    this.again = false;
    this.lastLoad = 0;
    this.stopLive = null;
    this.width = 0;
    for (const m of Object.keys(METRICS)) this.metric.append(el("option", { value: m }, m));
    this.metric.addEventListener("change", () => this.draw());
    this.param.addEventListener("change", () => this.drawParam());
    this.$("sweep-csv").addEventListener("click", () => this.csv());
    new ResizeObserver(() => {
      const w = this.chartBox.clientWidth;
      if (w && w !== this.width) this.draw();
    }).observe(this.chartBox);
  }

  /** Show sweep `id` (its record, rows and runs), following it live until it ends. */
  async open(id) {
    if (this.stopLive) { this.stopLive(); this.stopLive = null; }
    if (this.id !== id) { this.sort = null; this.rows = []; this.runs = []; this.shown = null; }
    this.id = id;
    this.detail.hidden = false;
    await this.reload();
    if (this.id === id && this.sweep && !TERMINAL.has(this.sweep.status)) this.follow(id);
  }

  close() {
    if (this.stopLive) { this.stopLive(); this.stopLive = null; }
    this.id = null;
  }

  follow(id) {
    this.stopLive = this.api.followSweep(id, {
      onProgress: (p) => {
        if (this.id !== id || !this.sweep) return;
        this.sweep.progress = { done: p.done, failed: p.failed, total: p.total };
        this.sweep.status = p.status;
        this.header();
        this.reload();
      },
      onEnd: () => { if (this.id === id) { this.stopLive = null; this.reload(); } },
      onError: () => { /* the list's 2 s refresh goes on updating it */ },
    });
  }

  /** The list's newest record of the sweep: re-read rows and runs if its counts moved. */
  update(sweep) {
    if (sweep.id !== this.id) return;
    if (this.shown !== this.stamp(sweep)) this.reload();
  }

  stamp(s) { return `${s.id}:${s.status}:${s.progress.done}:${s.progress.failed}`; }

  async reload() {
    if (this.loading) { this.again = true; return; }
    this.loading = true;
    const id = this.id;
    try {
      const wait = this.lastLoad + reloadGap(this.runs.length) - performance.now();
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
      this.lastLoad = performance.now();
      // the record first: rows and runs read after it hold at least what it counts
      const sweep = await this.api.sweep(id);
      const [runs, rows] = [await this.api.sweepRuns(id), await this.api.sweepRows(id)];
      if (id !== this.id) return;
      this.sweep = sweep;
      this.runs = runs;
      this.rows = rows;
      this.shown = this.stamp(sweep);
      this.header();
      this.table();
      this.params();
      this.draw();
    } catch (err) {
      if (id === this.id) this.onError(err);
    } finally {
      this.loading = false;
      if (this.again && id === this.id) { this.again = false; this.reload(); }
    }
  }

  get keys() { return (this.sweep && this.sweep.group_keys) || []; }

  header() {
    const s = this.sweep, p = s.progress;
    this.$("sweep-title").textContent = `${s.name} — ${s.status}`;
    this.$("sweep-title").dataset.status = s.status;
    const bar = this.$("sweep-progress");
    bar.max = Math.max(p.total, 1);
    bar.value = p.done + p.failed;
    this.$("sweep-progress-text").textContent = `${p.done} done, ${p.failed} failed, ${p.total} runs in ${s.batches} batches`;
  }

  legend(rows) {
    const items = [...plannerColours(rows)].map(([name, colour]) => {
      const li = el("li", { "data-planner": name });
      const sw = el("svg", { width: 14, height: 14, viewBox: "0 0 14 14", "aria-hidden": "true" });
      sw.append(el("circle", { cx: 7, cy: 7, r: 5, fill: colour }));
      li.append(sw, document.createTextNode(name || "the scenarios' planner"));
      return li;
    });
    const glyph = (draw, text) => {
      const li = el("li", { class: "glyph" });
      const sw = el("svg", { width: 22, height: 16, viewBox: "0 0 22 16", "aria-hidden": "true" });
      draw(sw);
      li.append(sw, document.createTextNode(text));
      return li;
    };
    items.push(
      glyph((sw) => sw.append(el("rect", { x: 5, y: 3, width: 12, height: 10, class: "box", fill: "#666", stroke: "#666" }),
        el("line", { x1: 5, x2: 17, y1: 8, y2: 8, class: "median", stroke: "#666" })), "median and quartiles of the runs"),
      glyph((sw) => sw.append(el("line", { x1: 11, x2: 11, y1: 1, y2: 15, class: "ci-bar" }),
        el("path", { d: "M11,3.5L15.5,8L11,12.5L6.5,8Z", class: "mean" })), "mean and its 95 % interval"),
    );
    this.$("sweep-legend").replaceChildren(...items);
  }

  draw() {
    const metric = this.metric.value;
    const note = this.$("sweep-chart-note");
    this.legend(this.rows);
    this.width = this.chartBox.clientWidth;
    if (!this.width) return;  // hidden: drawn when shown (the resize observer)
    if (!this.rows.length) {
      this.chart.replaceChildren();
      note.textContent = this.sweep && !TERMINAL.has(this.sweep.status) ? "No run has finished yet: the chart fills in as runs end." : "This sweep has no finished runs.";
      this.drawParam();
      return;
    }
    const res = groupChart(this.chart, {
      rows: this.rows, runs: this.runs, keys: this.keys, metric, width: this.width - 2,
      onPick: (run) => this.onPick(this.sweep, run),
    });
    const m = METRICS[metric];
    const none = this.runs.filter((r) => r[m.run] === null || r[m.run] === undefined).length;
    const n = (k, one, many) => `${k} ${k === 1 ? one : many}`;
    note.textContent = `${n(res.dots, "run", "runs")} in ${n(res.groups, "group", "groups")}: each dot is a run (click one to replay it)`
      + (m.ci ? "" : `; no interval for ${metric} (the API computes them for the ratios and the success rate)`)
      + (none ? `; ${none} with ${m.none}, marked × above the plot` : "") + ".";
    this.drawParam();
  }

  /** The numeric grid parameters (not the variant's index) in the parameter select. */
  params() {
    const numeric = this.keys.filter((k) => k !== "variant" && this.rows.some((r) => typeof r.group[k] === "number"));
    const before = this.param.value;
    this.param.replaceChildren(...numeric.map((k) => el("option", { value: k }, k)));
    if (numeric.includes(before)) this.param.value = before;
    this.$("sweep-param-box").hidden = !numeric.length;
  }

  drawParam() {
    const param = this.param.value, metric = this.metric.value;
    const note = this.$("sweep-plot-note");
    if (!param || this.$("sweep-param-box").hidden) { this.plot.replaceChildren(); return; }
    const n = paramPlot(this.plot, { rows: this.rows, runs: this.runs, keys: this.keys, param, metric, width: Math.max(this.width, 600) - 2 });
    const band = METRICS[metric].ci ? "mean, band: 95 % bootstrap interval" : "median of the runs, band: quartiles";
    note.textContent = n ? `${metric} (${band}) against ${param}` : `No ${metric} values yet.`;
  }

  table() {
    const keys = this.keys;
    const cols = [
      ...keys.map((k) => [k, null, (r) => r.group[k], (r) => (r.group[k] === null || r.group[k] === undefined ? "–" : String(r.group[k]))]),
      ...COLUMNS,
    ];
    const top = el("tr"), sub = el("tr");
    cols.forEach((c, i) => {
      const [head, subhead] = c;
      const th = el("th", { scope: "col", "data-col": i });
      const b = el("button", { type: "button", class: "sort", title: `sort by ${head}${subhead ? ` ${subhead}` : ""}` }, subhead || head);
      b.addEventListener("click", () => this.sortBy(i));
      th.append(b);
      if (this.sort && this.sort.col === i) th.setAttribute("aria-sort", this.sort.dir > 0 ? "ascending" : "descending");
      th.classList.add(i < keys.length ? "key" : "num");
      if (!subhead) { th.rowSpan = 2; top.append(th); return; }
      sub.append(th);
      if (i === 0 || cols[i - 1][0] !== head) {
        const span = cols.filter((d) => d[0] === head && d[1]).length;
        top.append(el("th", { scope: "colgroup", colspan: span, class: "group-head" }, head));
      }
    });
    this.$("sweep-rows-head").replaceChildren(top, sub);
    const order = this.rows.map((r, i) => i);
    if (this.sort) {
      const get = cols[this.sort.col][2];
      const dir = this.sort.dir;
      order.sort((a, b) => {
        const va = get(this.rows[a]), vb = get(this.rows[b]);
        const na = va === null || va === undefined, nb = vb === null || vb === undefined;
        if (na || nb) return Number(na) - Number(nb) || a - b;  // no value: last either way
        return compare(va, vb) * dir || a - b;
      });
    }
    const trs = order.map((i) => {
      const r = this.rows[i];
      const tr = el("tr", { "data-group-index": i });
      cols.forEach((c, j) => tr.append(el("td", { class: j >= keys.length ? "num" : keys[j] === "scenarios" ? "key set" : "key" }, c[3](r))));
      return tr;
    });
    this.$("sweep-rows-body").replaceChildren(...trs);
  }

  sortBy(col) {
    this.sort = this.sort && this.sort.col === col ? { col, dir: -this.sort.dir } : { col, dir: 1 };
    this.table();
    const b = this.root.querySelector(`#sweep-rows-head th[data-col="${col}"] button`);
    if (b) b.focus();
  }

  async csv() {
    const s = this.sweep;
    if (!s) return;
    try {
      save(await this.api.sweepCsv(s.id), `sweep-${safeName(s.name)}-${s.id.slice(0, 8)}.csv`);
    } catch (err) { this.onError(err); }
  }
}

/** The Sweeps tab's list. `onOpen(id)`: a sweep was chosen (the page shows its view). */
export class SweepsList {
  constructor(api, root, { onOpen, onError }) {
    this.api = api;
    this.body = root.querySelector("#sweeps-body");
    this.note = root.querySelector("#sweeps-note");
    this.onOpen = onOpen;
    this.onError = onError;
    this.current = null;
    this.onUpdate = null;  // called with each refreshed record of the current sweep
    this.timer = null;
    this.busy = false;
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
      if (cur && this.onUpdate) this.onUpdate(cur);
    } catch (err) {
      this.note.textContent = `sweeps: ${err.message}`;
    } finally { this.busy = false; }
  }

  setCurrent(id) {
    this.current = id;
    for (const tr of this.body.rows) tr.classList.toggle("current", tr.dataset.id === id);
  }

  render(page) {
    this.note.textContent = page.total ? `${page.total} sweep(s)` : "no sweeps yet (POST v1/sweeps, or pathchase sweep SPEC.json)";
    const trs = page.sweeps.map((s) => {
      const tr = el("tr", { "data-id": s.id });
      if (s.id === this.current) tr.classList.add("current");
      const name = el("td");
      const open = el("button", { type: "button", class: "linkish", title: `open sweep ${s.id}` }, s.name || s.id.slice(0, 8));
      open.addEventListener("click", () => this.onOpen(s.id));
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
}
