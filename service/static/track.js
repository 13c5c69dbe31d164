// A chase as the page knows it: grown event by event while a job runs, or whole from a result
// document. Index k is iteration k (0 = the start state), as in the result document (docs/result.md).

export class Track {
  /** `scenario` may be null when the page does not know it (a job submitted elsewhere). */
  constructor(scenario) {
    this.scenario = scenario || null;
    this.target = scenario ? [scenario.target.start.slice()] : [];
    this.chaser = scenario ? [scenario.chaser.start.slice()] : [];
    this.modes = { target: [null], chaser: [null] };
    const nd = scenario ? (scenario.dynamic_obstacles || []).length : 0;
    this.offsets = [Array.from({ length: nd }, () => [0, 0])];  // [k][j]
    this.n = 0;                    // iterations held
    this.maxIterations = scenario ? scenario.max_iterations || 1000 : 1000;
    this.captureIteration = null;
    this.final = null;             // the result document, once known
  }

  /** One `progress` event of /v1/jobs/{id}/events. Out-of-order or repeated ones are ignored. */
  push(ev) {
    if (ev.iteration !== this.n + 1) return false;
    this.target.push(ev.target);
    this.chaser.push(ev.chaser);
    this.modes.target.push(ev.modes ? ev.modes.target : null);
    this.modes.chaser.push(ev.modes ? ev.modes.chaser : null);
    this.offsets.push(ev.offsets || []);
    this.n = ev.iteration;
    if (ev.max_iterations) this.maxIterations = ev.max_iterations;
    return true;
  }

  offsetsAt(k) { return this.offsets[Math.min(k, this.offsets.length - 1)] || []; }

  offset(k, j) {
    const o = this.offsetsAt(k)[j];
    return o || [0, 0];
  }

  /** The whole chase from a result document (pathchase.result/1). */
  static fromResult(result) {
    const t = new Track(result.scenario);
    t.target = result.trajectories.target;
    t.chaser = result.trajectories.chaser;
    const m = result.modes || {};
    t.modes = { target: [null, ...(m.target || [])], chaser: [null, ...(m.chaser || [])] };
    const offs = result.dynamic_obstacle_offsets || [];  // [j][k] -> [k][j]
    t.offsets = [];
    for (let k = 0; k <= result.iterations; k++) t.offsets.push(offs.map((o) => o[k] || [0, 0]));
    t.n = result.iterations;
    t.maxIterations = result.scenario.max_iterations;
    t.captureIteration = result.capture_iteration;
    t.final = result;
    return t;
  }

  /** Path length (2) of a robot up to iteration k. */
  pathLength(who, k) {
    const p = this[who];
    let s = 0;
    for (let i = 1; i <= Math.min(k, p.length - 1); i++) s += Math.hypot(p[i][0] - p[i - 1][0], p[i][1] - p[i - 1][1]);
    return s;
  }

  /** How many of the first k iterations moved the chaser in each mode. */
  modeCounts(who, k) {
    const out = {};
    for (let i = 1; i <= Math.min(k, this.modes[who].length - 1); i++) {
      const m = this.modes[who][i] || "?";
      out[m] = (out[m] || 0) + 1;
    }
    return out;
  }
}

/** A scenario document in the shape the scene needs, or null when it lacks the essentials. */
export function drawable(doc) {
  const pt = (p) => Array.isArray(p) && p.length === 2 && p.every((v) => typeof v === "number" && Number.isFinite(v));
  if (!doc || typeof doc !== "object" || !doc.room || !doc.target || !doc.chaser) return null;
  const r = doc.room;
  if (![r.xmin, r.ymin, r.xmax, r.ymax].every((v) => typeof v === "number" && Number.isFinite(v)) || r.xmax <= r.xmin || r.ymax <= r.ymin) return null;
  if (!pt(doc.target.start) || !pt(doc.chaser.start)) return null;
  const okShape = (s) => s && ((s.type === "circle" && pt(s.center) && typeof s.radius === "number" && s.radius > 0 && Number.isFinite(s.radius))
    || (s.type === "rectangle" && pt(s.min) && pt(s.max) && s.max[0] > s.min[0] && s.max[1] > s.min[1])
    || (s.type === "polygon" && Array.isArray(s.points) && s.points.length >= 3 && s.points.every(pt)));
  const statics = Array.isArray(doc.static_obstacles) ? doc.static_obstacles.filter(okShape) : [];
  const dyns = Array.isArray(doc.dynamic_obstacles) ? doc.dynamic_obstacles.filter((d) => d && okShape(d.shape)) : [];
  return {
    ...doc,
    static_obstacles: statics,
    dynamic_obstacles: dyns,
    target: { ...doc.target, goal: pt(doc.target.goal) ? doc.target.goal : doc.target.start },
  };
}
