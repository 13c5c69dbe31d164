// A sweep's results as SVG charts, built with DOM calls (no inline style or script, so the
// page's strict CSP holds; no chart library, so nothing is fetched from anywhere).
//
// groupChart: every group of GET v1/sweeps/{id}/rows as one mark — its runs as dots over a box
// (median and quartiles of the runs' values) and, beside it, the mean with the 95 % interval
// the API computed. Groups are clustered by scenario set along x, coloured by planner, and
// split into facets by knowledge and variant. paramPlot: the metric against a numeric grid
// parameter, one line per combination of the other group values, with its band.

const SVG = "http://www.w3.org/2000/svg";
// Okabe–Ito, reordered so that the first planners get the most distinct colours on white
export const PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#666666", "#000000"];
const FACET_KEYS = ["knowledge", "variant"];

// metric → where its values are: `run` the per-run field of GET …/runs, `mean` and `ci` the
// row fields of GET …/rows (null when the API computes no interval for it), `none` what a run
// without a value means, `digits` for the table
export const METRICS = {
  "capture ratio": { run: "capture_ratio", mean: "mean_capture_ratio", ci: "capture_ratio_ci95", none: "no capture" },
  "path ratio": { run: "path_ratio", mean: "mean_path_ratio", ci: "path_ratio_ci95", none: "no value" },
  "success rate": { run: "success", mean: "success_rate", ci: "success_rate_ci95", none: "failed" },
  "iterations": { run: "iterations", mean: null, ci: null, none: "failed" },
  "ms per iteration (wall)": { run: "iteration_ms", mean: null, ci: null, none: "failed" },
};

export function el(tag, attrs = {}, text) {
  const e = ["svg", "line", "polyline", "polygon", "path", "text", "circle", "rect", "g", "title"].includes(tag)
    ? document.createElementNS(SVG, tag) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

export function fmt(v, digits = 3) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(digits);
  return String(v);
}

/** A run's value of a metric: a finite number, or null (no capture, a failed run…). */
export function runValue(run, metric) {
  const v = run[METRICS[metric].run];
  if (typeof v === "boolean") return v ? 1 : 0;
  return typeof v === "number" && Number.isFinite(v) ? v : null;
}

/** The q-quantile of sorted values, linearly interpolated (numpy's default). */
export function quantile(sorted, q) {
  if (!sorted.length) return null;
  const h = (sorted.length - 1) * q, i = Math.floor(h);
  return i + 1 < sorted.length ? sorted[i] + (h - i) * (sorted[i + 1] - sorted[i]) : sorted[i];
}

export function groupKey(group, keys) { return JSON.stringify(keys.map((k) => group[k] ?? null)); }

/** Per row (same order): its runs, their sorted values, quartiles, and the API's mean and interval. */
export function summaries(rows, runs, keys, metric) {
  const m = METRICS[metric];
  const byKey = new Map(rows.map((r, i) => [groupKey(r.group, keys), i]));
  const out = rows.map((row, index) => ({ index, row, runs: [], values: [] }));
  for (const run of runs) {
    const i = byKey.get(groupKey(run.group || {}, keys));
    if (i === undefined) continue;  // a run finished after the rows were read: next refresh
    out[i].runs.push(run);
    const v = runValue(run, metric);
    if (v !== null) out[i].values.push(v);
  }
  for (const s of out) {
    s.values.sort((a, b) => a - b);
    s.q1 = quantile(s.values, 0.25);
    s.median = quantile(s.values, 0.5);
    s.q3 = quantile(s.values, 0.75);
    s.mean = m.mean ? s.row[m.mean] : null;
    s.ci = m.ci && Array.isArray(s.row[m.ci]) ? s.row[m.ci] : null;
  }
  return out;
}

/** Nice tick values covering [lo, hi]. */
export function ticks(lo, hi, n = 5) {
  const span = hi - lo;
  if (!(span > 0)) return { values: [lo], digits: 3 };
  const raw = span / n, mag = 10 ** Math.floor(Math.log10(raw)), f = raw / mag;
  const step = (f >= 7.5 ? 10 : f >= 3.5 ? 5 : f >= 1.5 ? 2 : 1) * mag;
  const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  const out = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) out.push(Number(v.toFixed(digits)));
  return { values: out, digits };
}

function extent(values, { min0 = false, fixed = null } = {}) {
  if (fixed) return fixed;
  let lo = Math.min(...values), hi = Math.max(...values);
  if (!Number.isFinite(lo)) return [0, 1];
  if (min0) lo = Math.min(lo, 0);
  if (lo === hi) { const d = Math.abs(lo) * 0.1 || 0.5; lo -= d; hi += d; }
  const pad = (hi - lo) * 0.06;
  return [min0 && lo >= 0 ? lo : lo - pad, hi + pad];
}

function uniq(values) {
  const seen = new Map();
  for (const v of values) { const k = JSON.stringify(v); if (!seen.has(k)) seen.set(k, v); }
  return [...seen.values()];
}

/** planner name → colour, in the order the planners first appear in the rows. */
export function plannerColours(rows) {
  const names = uniq(rows.map((r) => r.group.planner ?? r.planner ?? ""));
  return new Map(names.map((n, i) => [n, PALETTE[i % PALETTE.length]]));
}

function facetLabel(keys, values) {
  return keys.map((k, i) => (k === "variant" ? `variant ${values[i]}` : `${k}: ${values[i]}`)).join(" · ");
}

// the i-th of n dots' place across its box, in [-0.5, 0.5]: evenly spread, so that equal values stay apart
function spread(i, n) { return n > 1 ? i / (n - 1) - 0.5 : 0; }

/**
 * Draw the per-group chart into `svg` (width: its box's). `onPick(run)` is called when a run's
 * dot is clicked or activated with the keyboard.
 */
export function groupChart(svg, { rows, runs, keys, metric, width, onPick }) {
  svg.replaceChildren();
  const W = Math.max(420, Math.floor(width));
  const m = METRICS[metric];
  const sums = summaries(rows, runs, keys, metric);
  const facetKeys = keys.filter((k) => FACET_KEYS.includes(k));
  const slotKeys = keys.filter((k) => k !== "scenarios" && !facetKeys.includes(k));
  const gridKeys = slotKeys.filter((k) => k !== "planner");
  const facets = uniq(rows.map((r) => facetKeys.map((k) => r.group[k])));
  const clusters = uniq(rows.map((r) => r.group.scenarios));
  const slots = uniq(rows.map((r) => slotKeys.map((k) => r.group[k])));
  const colours = plannerColours(rows);

  const all = sums.flatMap((s) => [...s.values, ...(s.ci || []), ...(s.mean !== null && s.mean !== undefined ? [s.mean] : [])]);
  const [y0, y1] = extent(all, { fixed: metric === "success rate" ? [-0.04, 1.04] : null, min0: metric !== "capture ratio" && metric !== "path ratio" });
  const { values: yt, digits } = ticks(y0, y1, 5);

  // the left margin holds the tick values, the "no value" label and the grid parameters' names
  const L = Math.min(150, Math.max(70, 12 + 6.2 * Math.max(m.none.length, gridKeys.join(", ").length))), R = 10, GAP = 18;
  const TITLE = facetKeys.length ? 20 : 4, STRIP = 24, PLOT = 230, BOTTOM = gridKeys.length ? 50 : 34;
  const slotMin = 30, clusterGap = 0.7;  // in slots
  const unitsPer = clusters.length * slots.length + (clusters.length - 1) * clusterGap;
  const minPanel = unitsPer * slotMin;
  const perRow = Math.max(1, Math.min(facets.length, Math.floor((W - L - R + GAP) / (minPanel + GAP))));
  const panelW = (W - L - R - GAP * (perRow - 1)) / perRow;
  const unit = panelW / unitsPer;
  const rowH = TITLE + STRIP + PLOT + BOTTOM;
  const nRows = Math.ceil(facets.length / perRow);
  const H = nRows * rowH + 6;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("width", String(W));
  svg.setAttribute("height", String(H));
  svg.dataset.metric = metric;

  const boxW = Math.max(6, Math.min(26, unit * 0.42));
  facets.forEach((fv, fi) => {
    const col = fi % perRow, row = Math.floor(fi / perRow);
    const px = L + col * (panelW + GAP), top = row * rowH + TITLE;
    const plotTop = top + STRIP, plotBottom = plotTop + PLOT;
    const sy = (v) => plotBottom - ((v - y0) / (y1 - y0)) * PLOT;
    const panel = el("g", { class: "facet", "data-facet": facetLabel(facetKeys, fv) || "all" });
    if (facetKeys.length) panel.append(el("text", { x: px + panelW / 2, y: top - 6, "text-anchor": "middle", class: "facet-title" }, facetLabel(facetKeys, fv)));
    // the y axis: ticks with their values (on the first panel of a row), grid lines across
    const axis = el("g", { class: "y-axis" });
    for (const t of yt) {
      axis.append(el("line", { x1: px, x2: px + panelW, y1: sy(t), y2: sy(t), class: "grid" }));
      if (col === 0) axis.append(el("text", { x: px - 6, y: sy(t) + 4, "text-anchor": "end", class: "tick", "data-value": t }, t.toFixed(digits)));
    }
    axis.append(el("rect", { x: px, y: plotTop, width: panelW, height: PLOT, class: "frame" }));
    axis.append(el("line", { x1: px, x2: px + panelW, y1: top + STRIP / 2, y2: top + STRIP / 2, class: "strip" }));
    if (col === 0) {
      axis.append(el("text", { x: px - 6, y: top + STRIP / 2 + 4, "text-anchor": "end", class: "tick none" }, m.none));
      if (gridKeys.length) axis.append(el("text", { x: px - 6, y: plotBottom + 15, "text-anchor": "end", class: "slot-label" }, gridKeys.join(", ")));
      const my = plotTop + PLOT / 2;
      axis.append(el("text", { x: 14, y: my, transform: `rotate(-90 14 ${my})`, "text-anchor": "middle", class: "axis-title" }, metric));
    }
    panel.append(axis);
    clusters.forEach((cl, ci) => {
      const cx0 = px + ci * (slots.length + clusterGap) * unit;
      panel.append(el("text", { x: cx0 + (slots.length * unit) / 2, y: plotBottom + (gridKeys.length ? 34 : 18), "text-anchor": "middle", class: "cluster-label" }, cl));
      if (ci > 0) panel.append(el("line", { x1: cx0 - (clusterGap * unit) / 2, x2: cx0 - (clusterGap * unit) / 2, y1: plotTop, y2: plotBottom, class: "cluster-sep" }));
      slots.forEach((sv, si) => {
        const cx = cx0 + (si + 0.5) * unit;
        if (gridKeys.length) {
          const label = gridKeys.map((k) => String(sv[slotKeys.indexOf(k)])).join(", ");
          panel.append(el("text", { x: cx, y: plotBottom + 15, "text-anchor": "middle", class: "slot-label" }, label));
        }
        const s = sums.find((q) => q.row.group.scenarios === cl
          && facetKeys.every((k, i) => q.row.group[k] === fv[i]) && slotKeys.every((k, i) => q.row.group[k] === sv[i]));
        if (s) panel.append(mark(s, { cx, unit, boxW, sy, stripY: top + STRIP / 2, colour: colours.get(s.row.group.planner ?? s.row.planner ?? "") || PALETTE[0], keys, metric, digits }));
      });
    });
    svg.append(panel);
  });

  const pick = (e) => {
    const dot = e.target.closest && e.target.closest("[data-run-index]");
    if (!dot || !onPick) return;
    const run = runs.find((r) => String(r.index) === dot.dataset.runIndex);
    if (run) onPick(run);
  };
  svg.onclick = pick;
  svg.onkeydown = (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); pick(e); } };
  return { groups: sums.length, dots: sums.reduce((a, s) => a + s.runs.length, 0) };
}

function describeRun(run, metric) {
  const v = runValue(run, metric);
  const what = `${run.scenario}, seed ${run.seed}: ${run.outcome}${run.capture_iteration !== null && run.capture_iteration !== undefined ? ` at ${run.capture_iteration}` : ""}`;
  return `run ${run.index} (${what}) — ${metric} ${v === null ? METRICS[metric].none : fmt(v)}; click to replay`;
}

function mark(s, { cx, unit, boxW, sy, stripY, colour, keys, metric, digits }) {
  const g = el("g", { class: "group-mark", "data-group-index": s.index, "data-planner": s.row.group.planner ?? "", "data-colour": colour });
  const label = keys.map((k) => `${k} ${fmt(s.row.group[k])}`).join(", ");
  const bx = cx - unit * 0.12;  // the box and dots a little left, the interval to their right
  const ciX = Math.min(cx + unit * 0.4, bx + boxW / 2 + 8);
  const d = digits + 1;
  if (s.values.length) {
    const box = el("rect", { x: bx - boxW / 2, y: sy(s.q3), width: boxW, height: Math.max(1, sy(s.q1) - sy(s.q3)), fill: colour, stroke: colour, class: "box" });
    box.append(el("title", {}, `${label}: ${s.runs.length} runs, median ${fmt(s.median, d)}, quartiles ${fmt(s.q1, d)} – ${fmt(s.q3, d)}`));
    g.append(box, el("line", { x1: bx - boxW / 2, x2: bx + boxW / 2, y1: sy(s.median), y2: sy(s.median), stroke: colour, class: "median" }));
  }
  s.runs.forEach((run, i) => {
    const v = runValue(run, metric);
    const x = bx + spread(i, s.runs.length) * boxW * 1.2;
    const attrs = { "data-run-index": run.index, tabindex: 0, role: "button", "aria-label": describeRun(run, metric), class: "run" };
    let dot;
    if (v === null) {  // no value: a cross in the strip above the plot
      dot = el("path", { ...attrs, d: `M${x - 3},${stripY - 3}L${x + 3},${stripY + 3}M${x - 3},${stripY + 3}L${x + 3},${stripY - 3}`, stroke: colour, class: "run none" });
    } else {
      dot = el("circle", { ...attrs, cx: x, cy: sy(v), r: 3.4, fill: colour });
    }
    dot.append(el("title", {}, describeRun(run, metric)));
    g.append(dot);
  });
  if (s.ci) {
    const [lo, hi] = s.ci;
    const ci = el("g", { class: "ci" });
    ci.append(el("line", { x1: ciX, x2: ciX, y1: sy(lo), y2: sy(hi), class: "ci-bar" }),
      el("line", { x1: ciX - 4, x2: ciX + 4, y1: sy(lo), y2: sy(lo), class: "ci-cap" }),
      el("line", { x1: ciX - 4, x2: ciX + 4, y1: sy(hi), y2: sy(hi), class: "ci-cap" }));
    if (typeof s.mean === "number") {
      const y = sy(s.mean);
      ci.append(el("path", { d: `M${ciX},${y - 4.5}L${ciX + 4.5},${y}L${ciX},${y + 4.5}L${ciX - 4.5},${y}Z`, class: "mean" }));
    }
    ci.append(el("title", {}, `${label}: mean ${fmt(s.mean, d)}, 95 % interval ${fmt(lo, d)} – ${fmt(hi, d)}`));
    g.append(ci);
  }
  return g;
}

/** Series of {x, y, lo, hi} per combination of the group values other than `param`: the API's
 *  mean and 95 % interval where it computes one, else the runs' median and quartiles. */
export function series(rows, runs, keys, param, metric) {
  const sums = summaries(rows, runs, keys, metric);
  const out = new Map();
  for (const s of sums) {
    const x = s.row.group[param];
    const withCi = s.ci && typeof s.mean === "number";
    if (typeof x !== "number" || (!withCi && s.median === null)) continue;
    const rest = keys.filter((k) => k !== param).map((k) => `${k}=${s.row.group[k]}`).join(", ");
    if (!out.has(rest)) out.set(rest, { planner: s.row.group.planner ?? s.row.planner ?? "", points: [] });
    out.get(rest).points.push(withCi ? { x, y: s.mean, lo: s.ci[0], hi: s.ci[1] } : { x, y: s.median, lo: s.q1, hi: s.q3 });
  }
  for (const line of out.values()) line.points.sort((a, b) => a.x - b.x);
  return out;
}

// a series' name in the legend (without the scenario set when there is only one), at most 30 characters
function short(name, oneSet) {
  const s = (oneSet ? name.replace(/^scenarios=[^,]*(, )?/, "") : name) || name || "all";
  return s.length > 30 ? `${s.slice(0, 29)}…` : s;
}

/** The metric against `param`: one line per other combination, with its band. */
export function paramPlot(svg, { rows, runs, keys, param, metric, width }) {
  svg.replaceChildren();
  const data = series(rows, runs, keys, param, metric);
  const pts = [...data.values()].flatMap((l) => l.points);
  if (!pts.length) return 0;
  const W = Math.max(420, Math.floor(width)), H = 300, L = 62, R = 220, T = 12, B = 40;
  const xs = pts.map((q) => q.x);
  let [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  if (x0 === x1) { x0 -= 1; x1 += 1; }
  const [y0, y1] = extent(pts.flatMap((q) => [q.lo, q.hi, q.y]), { fixed: metric === "success rate" ? [-0.04, 1.04] : null });
  const sx = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - R);
  const sy = (y) => H - B - ((y - y0) / (y1 - y0)) * (H - T - B);
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("width", String(W));
  svg.setAttribute("height", String(H));
  const axis = el("g", { class: "y-axis" });
  const yt = ticks(y0, y1, 5);
  for (const t of yt.values) {
    axis.append(el("line", { x1: L, x2: W - R, y1: sy(t), y2: sy(t), class: "grid" }),
      el("text", { x: L - 6, y: sy(t) + 4, "text-anchor": "end", class: "tick" }, t.toFixed(yt.digits)));
  }
  const xt = ticks(x0, x1, 6);
  for (const t of xt.values) {
    axis.append(el("line", { x1: sx(t), x2: sx(t), y1: H - B, y2: H - B + 4, class: "axis" }),
      el("text", { x: sx(t), y: H - B + 16, "text-anchor": "middle", class: "tick" }, t.toFixed(xt.digits)));
  }
  axis.append(el("rect", { x: L, y: T, width: W - L - R, height: H - T - B, class: "frame" }),
    el("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle", class: "axis-title" }, param),
    el("text", { x: 14, y: (T + H - B) / 2, transform: `rotate(-90 14 ${(T + H - B) / 2})`, "text-anchor": "middle", class: "axis-title" }, metric));
  svg.append(axis);
  const colours = plannerColours(rows);
  const oneSet = uniq(rows.map((r) => r.group.scenarios)).length === 1;
  const dashes = new Map();
  let i = 0;
  for (const [name, line] of data) {
    const colour = colours.get(line.planner) || PALETTE[0];
    const n = dashes.get(line.planner) || 0;
    dashes.set(line.planner, n + 1);
    const q = line.points;
    const band = [...q.map((p) => `${sx(p.x)},${sy(p.hi)}`), ...q.slice().reverse().map((p) => `${sx(p.x)},${sy(p.lo)}`)];
    const g = el("g", { class: "series", "data-series": name });
    g.append(el("polygon", { points: band.join(" "), fill: colour, class: "band" }),
      el("polyline", { points: q.map((p) => `${sx(p.x)},${sy(p.y)}`).join(" "), stroke: colour, "stroke-dasharray": n ? ["6 3", "2 3", "8 3 2 3"][(n - 1) % 3] : null, class: "mean" }));
    for (const p of q) g.append(el("circle", { cx: sx(p.x), cy: sy(p.y), r: 3.5, fill: colour }));
    const ly = T + 8 + 16 * i++;
    g.append(el("line", { x1: W - R + 12, x2: W - R + 32, y1: ly, y2: ly, stroke: colour, "stroke-dasharray": n ? ["6 3", "2 3", "8 3 2 3"][(n - 1) % 3] : null, class: "mean" }),
      el("text", { x: W - R + 38, y: ly + 4, class: "series-name" }, short(name, oneSet)));
    svg.append(g);
  }
  return data.size;
}
