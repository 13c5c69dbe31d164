// Drawing a chase on a canvas, and the geometry it needs (shapes, the chaser's range sensors).
//
// The colours are clients.render.COLOURS (Okabe–Ito, safe for the common colour-vision
// deficiencies); tests/browser/test_static.py checks that both stay the same. Besides colour,
// every element differs in shape or line style: starts are squares, the goal a star, robots
// discs, wall following (ODA) is drawn dashed, moving obstacles carry a dashed track.

export const COLOURS = {
  target: "#0072B2",
  chaser: "#D55E00",
  goal: "#CC79A7",
  dynamic: "#009E73",
  static: "#333333",
  capture: "#000000",
  room: "#000000",
};

const CIRCLE_SIDES = 64;  // the geometry's circumscribed 64-gon (README: Shapes)

/** The vertices of a shape as [[x, y], ...]; a circle as the circumscribed 64-gon. */
export function ring(shape) {
  if (shape.type === "rectangle") {
    const [x0, y0] = shape.min, [x1, y1] = shape.max;
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
  }
  if (shape.type === "circle") {
    const r = shape.radius / Math.cos(Math.PI / CIRCLE_SIDES), [cx, cy] = shape.center, out = [];
    for (let i = 0; i < CIRCLE_SIDES; i++) {
      const a = (2 * Math.PI * i) / CIRCLE_SIDES;
      out.push([cx + r * Math.cos(a), cy + r * Math.sin(a)]);
    }
    return out;
  }
  return shape.points;
}

export function centroid(shape) {
  if (shape.type === "circle") return shape.center;
  const p = ring(shape);
  let a = 0, cx = 0, cy = 0;
  for (let i = 0; i < p.length; i++) {
    const j = (i + 1) % p.length, c = p[i][0] * p[j][1] - p[j][0] * p[i][1];
    a += c; cx += (p[i][0] + p[j][0]) * c; cy += (p[i][1] + p[j][1]) * c;
  }
  if (Math.abs(a) < 1e-12) {
    return [p.reduce((s, q) => s + q[0], 0) / p.length, p.reduce((s, q) => s + q[1], 0) / p.length];
  }
  return [cx / (3 * a), cy / (3 * a)];
}

function bbox(pts) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of pts) { if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y; }
  return [x0, y0, x1, y1];
}

function inside(pts, x, y) {
  let c = false;
  for (let i = 0, j = pts.length - 1; i < pts.length; j = i++) {
    const [xi, yi] = pts[i], [xj, yj] = pts[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) c = !c;
  }
  return c;
}

/** Obstacles prepared for the sensors: rings and boxes, once per scenario. */
export function prepareObstacles(scenario) {
  const prep = (shape) => { const r = ring(shape); return { ring: r, box: bbox(r) }; };
  return {
    statics: (scenario.static_obstacles || []).map(prep),
    dynamics: (scenario.dynamic_obstacles || []).map((d) => prep(d.shape)),
  };
}

/**
 * The n range sensors of §5.1 at p (what planner_core.paper.sensors.sense computes): sensor i covers
 * the bearings [i·Δ, (i+1)·Δ), Δ = 360°/n, clockwise from +y; its reading is the distance to
 * the nearest obstacle point inside that cone, or sr when there is none. Returns, per sensor,
 * {range, hit: [x, y] | null}. Dynamic obstacles are taken at `offsets` (one [dx, dy] each).
 */
export function sense(prepared, offsets, p, n, sr) {
  const out = [];
  const width = (2 * Math.PI) / n;
  const dirs = [];
  for (let i = 0; i <= n; i++) { const b = i * width; dirs.push([Math.sin(b), Math.cos(b)]); }
  for (let i = 0; i < n; i++) out.push({ range: sr, hit: null });
  const [px, py] = p;
  const visit = (ob, dx, dy) => {
    const [x0, y0, x1, y1] = ob.box;
    if (px < x0 + dx - sr || px > x1 + dx + sr || py < y0 + dy - sr || py > y1 + dy + sr) return;
    const pts = ob.ring, m = pts.length;
    if (inside(pts, px - dx, py - dy)) { for (const s of out) { s.range = 0; s.hit = [px, py]; } return; }
    for (let e = 0; e < m; e++) {
      const ax = pts[e][0] + dx - px, ay = pts[e][1] + dy - py;
      const bx = pts[(e + 1) % m][0] + dx - px, by = pts[(e + 1) % m][1] + dy - py;
      const ex = bx - ax, ey = by - ay;
      for (let i = 0; i < n; i++) {
        // the cone is {v : cross(u0, v) <= 0 and cross(u1, v) >= 0} (Δ < 180°); v(t) = a + t·e
        let t0 = 0, t1 = 1;
        const clip = (c0, c1, sign) => {  // keep t where sign·(c0 + t(c1 − c0)) >= 0
          const f0 = sign * c0, f1 = sign * c1;
          if (f0 < 0 && f1 < 0) { t0 = 1; t1 = 0; return; }
          if (f0 >= 0 && f1 >= 0) return;
          const t = f0 / (f0 - f1);
          if (f0 < 0) t0 = Math.max(t0, t); else t1 = Math.min(t1, t);
        };
        const [u0x, u0y] = dirs[i], [u1x, u1y] = dirs[i + 1];
        clip(u0x * ay - u0y * ax, u0x * by - u0y * bx, -1);
        if (t0 > t1) continue;
        clip(u1x * ay - u1y * ax, u1x * by - u1y * bx, 1);
        if (t0 > t1) continue;
        const ee = ex * ex + ey * ey;
        let t = ee > 0 ? -(ax * ex + ay * ey) / ee : 0;
        t = Math.min(t1, Math.max(t0, t));
        const qx = ax + t * ex, qy = ay + t * ey, d = Math.hypot(qx, qy);
        if (d < out[i].range) { out[i].range = d; out[i].hit = [px + qx, py + qy]; }
      }
    }
  };
  for (const ob of prepared.statics) visit(ob, 0, 0);
  prepared.dynamics.forEach((ob, j) => { const o = offsets && offsets[j] ? offsets[j] : [0, 0]; visit(ob, o[0], o[1]); });
  return out;
}

export function modeLabel(mode) {
  if (!mode) return "—";
  if (mode === "pso-ba") return "PSO–BA";
  if (mode === "oda") return "ODA (wall following)";
  return mode;
}

/** Draws one frame of a Track (see track.js) on a canvas that fits its box. */
export class Scene {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.track = null;
    this.cssW = 0; this.cssH = 0; this.scale = 1; this.pad = 0;
    this.options = { sensors: true, tracks: true, caption: true };
  }

  setTrack(track) {
    this.track = track;
    this.prepared = track && track.scenario ? prepareObstacles(track.scenario) : null;
    this.refs = track && track.scenario ? (track.scenario.dynamic_obstacles || []).map((d) => centroid(d.shape)) : [];
  }

  /** Size the canvas to at most (w × h) CSS pixels at the room's aspect ratio. */
  fit(w, h) {
    const room = this.track && this.track.scenario ? this.track.scenario.room : { xmin: 0, ymin: 0, xmax: 1, ymax: 1 };
    const W = room.xmax - room.xmin, H = room.ymax - room.ymin;
    this.pad = 0.03 * Math.max(W, H);
    const scale = Math.max(0.0001, Math.min(w / (W + 2 * this.pad), h / (H + 2 * this.pad)));
    const cssW = Math.max(50, Math.floor((W + 2 * this.pad) * scale)), cssH = Math.max(50, Math.floor((H + 2 * this.pad) * scale));
    const dpr = window.devicePixelRatio || 1;
    this.scale = Math.min(cssW / (W + 2 * this.pad), cssH / (H + 2 * this.pad));
    this.cssW = cssW; this.cssH = cssH; this.room = room;
    this.canvas.style.width = `${cssW}px`;
    this.canvas.style.height = `${cssH}px`;
    this.canvas.width = Math.round(cssW * dpr);
    this.canvas.height = Math.round(cssH * dpr);
    this.dpr = dpr;
  }

  X(x) { return (x - this.room.xmin + this.pad) * this.scale; }
  Y(y) { return this.cssH - (y - this.room.ymin + this.pad) * this.scale; }

  shapePath(s, dx, dy) {
    const ctx = this.ctx;
    ctx.beginPath();
    if (s.type === "circle") {
      ctx.arc(this.X(s.center[0] + dx), this.Y(s.center[1] + dy), Math.max(0, s.radius * this.scale), 0, 2 * Math.PI);
    } else {
      const p = ring(s);
      ctx.moveTo(this.X(p[0][0] + dx), this.Y(p[0][1] + dy));
      for (let i = 1; i < p.length; i++) ctx.lineTo(this.X(p[i][0] + dx), this.Y(p[i][1] + dy));
    }
    ctx.closePath();
  }

  /** A robot's trail up to k: solid where its planner moved it, dashed in wall following. */
  trail(pts, modes, k, colour) {
    if (k < 1 || pts.length < 2) return;
    const ctx = this.ctx;
    ctx.save();
    ctx.strokeStyle = colour; ctx.lineWidth = 2.4; ctx.lineJoin = "round"; ctx.lineCap = "round";
    let i = 1;
    const last = Math.min(k, pts.length - 1);
    while (i <= last) {
      const oda = modes[i] === "oda";
      ctx.setLineDash(oda ? [5, 4] : []);
      ctx.beginPath();
      ctx.moveTo(this.X(pts[i - 1][0]), this.Y(pts[i - 1][1]));
      while (i <= last && (modes[i] === "oda") === oda) { ctx.lineTo(this.X(pts[i][0]), this.Y(pts[i][1])); i++; }
      ctx.stroke();
    }
    ctx.restore();
  }

  marker(kind, x, y, size, fill, edge, edgeWidth) {
    const ctx = this.ctx, px = this.X(x), py = this.Y(y), r = size / 2;
    ctx.save(); ctx.beginPath();
    if (kind === "square") ctx.rect(px - r, py - r, size, size);
    else if (kind === "star") {
      for (let i = 0; i < 10; i++) {
        const a = -Math.PI / 2 + (i * Math.PI) / 5, rr = i % 2 ? r * 0.45 : r;
        if (i === 0) ctx.moveTo(px + rr * Math.cos(a), py + rr * Math.sin(a)); else ctx.lineTo(px + rr * Math.cos(a), py + rr * Math.sin(a));
      }
      ctx.closePath();
    } else ctx.arc(px, py, r, 0, 2 * Math.PI);
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    if (edge) { ctx.strokeStyle = edge; ctx.lineWidth = edgeWidth || 1; ctx.stroke(); }
    ctx.restore();
  }

  /** The chaser's sensors at iteration k; returns the readings (or null). */
  sensors(k) {
    const t = this.track, sc = t.scenario, pl = sc.planner || {};
    const n = Number.isInteger(pl.n_sensors) && pl.n_sensors >= 4 && pl.n_sensors <= 360 ? pl.n_sensors : 12;
    const sr = typeof pl.sensing_range === "number" && pl.sensing_range > 0 && Number.isFinite(pl.sensing_range) ? pl.sensing_range : 10;
    const p = t.chaser[k];
    if (!p || !this.prepared) return null;
    const readings = sense(this.prepared, t.offsetsAt(k), p, n, sr);
    const ctx = this.ctx, px = this.X(p[0]), py = this.Y(p[1]);
    ctx.save();
    ctx.lineWidth = 1;
    ctx.setLineDash([2, 3]);
    ctx.strokeStyle = "rgba(0,0,0,0.35)";
    ctx.beginPath(); ctx.arc(px, py, Math.max(0, sr * this.scale), 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([]);
    const width = (2 * Math.PI) / n;
    readings.forEach((s, i) => {
      if (s.hit) {
        ctx.strokeStyle = "#000"; ctx.lineWidth = 1.2;
        ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(this.X(s.hit[0]), this.Y(s.hit[1])); ctx.stroke();
        ctx.fillStyle = "#000"; ctx.beginPath(); ctx.arc(this.X(s.hit[0]), this.Y(s.hit[1]), 2.2, 0, 2 * Math.PI); ctx.fill();
      } else {
        const b = (i + 0.5) * width, r = sr * this.scale;  // a tick at the end of a free cone
        ctx.strokeStyle = "rgba(0,0,0,0.3)"; ctx.lineWidth = 1;
        ctx.beginPath(); ctx.moveTo(px + 0.8 * r * Math.sin(b), py - 0.8 * r * Math.cos(b));
        ctx.lineTo(px + r * Math.sin(b), py - r * Math.cos(b)); ctx.stroke();
      }
    });
    ctx.restore();
    return readings;
  }

  /** Draw iteration k (clamped to what the track holds). */
  draw(k) {
    const ctx = this.ctx, t = this.track;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, this.cssW, this.cssH);
    if (!t || !t.scenario) return;
    const sc = t.scenario, room = sc.room;
    k = Math.max(0, Math.min(k, t.n));
    ctx.strokeStyle = COLOURS.room; ctx.lineWidth = 1.5; ctx.setLineDash([]);
    ctx.strokeRect(this.X(room.xmin), this.Y(room.ymax), (room.xmax - room.xmin) * this.scale, (room.ymax - room.ymin) * this.scale);
    const dyns = sc.dynamic_obstacles || [];
    if (this.options.tracks && k > 0) {  // the moving obstacles' tracks: their centroid over the offsets
      ctx.save(); ctx.strokeStyle = COLOURS.dynamic; ctx.lineWidth = 1; ctx.setLineDash([5, 4]);
      // at most ~200000 track vertices a frame: with many obstacles, only their recent tracks
      const from = Math.max(0, k - Math.floor(200000 / Math.max(1, dyns.length)));
      dyns.forEach((d, j) => {
        const ref = this.refs[j], o0 = t.offset(from, j);
        ctx.beginPath(); ctx.moveTo(this.X(ref[0] + o0[0]), this.Y(ref[1] + o0[1]));
        for (let i = from + 1; i <= k; i++) { const o = t.offset(i, j); ctx.lineTo(this.X(ref[0] + o[0]), this.Y(ref[1] + o[1])); }
        ctx.stroke();
      });
      ctx.restore();
    }
    ctx.lineWidth = 0.8; ctx.strokeStyle = "#000"; ctx.fillStyle = COLOURS.static;
    for (const s of sc.static_obstacles || []) { this.shapePath(s, 0, 0); ctx.fill(); ctx.stroke(); }
    ctx.fillStyle = COLOURS.dynamic; ctx.strokeStyle = "#00553d";
    dyns.forEach((d, j) => { const o = t.offset(k, j); this.shapePath(d.shape, o[0], o[1]); ctx.fill(); ctx.stroke(); });
    this.trail(t.target, t.modes.target, k, COLOURS.target);
    this.trail(t.chaser, t.modes.chaser, k, COLOURS.chaser);
    const T = t.target, H = t.chaser;
    this.marker("square", T[0][0], T[0][1], 9, "#fff", COLOURS.target, 2);
    this.marker("square", H[0][0], H[0][1], 9, "#fff", COLOURS.chaser, 2);
    this.marker("star", sc.target.goal[0], sc.target.goal[1], 16, COLOURS.goal, "#000", 0.7);
    let readings = null;
    if (this.options.sensors) readings = this.sensors(k);
    this.marker("circle", T[k][0], T[k][1], 11, COLOURS.target, "#000", 0.8);
    this.marker("circle", H[k][0], H[k][1], 11, COLOURS.chaser, "#000", 0.8);
    const cap = t.captureIteration;
    if (cap !== null && cap !== undefined && k >= cap) {
      this.marker("circle", (T[cap][0] + H[cap][0]) / 2, (T[cap][1] + H[cap][1]) / 2, 22, null, COLOURS.capture, 2);
    }
    if (this.options.caption) {
      const mode = k > 0 ? t.modes.chaser[k] : null;
      const text = `${sc.name || "unnamed"} · iteration ${k}${t.final ? ` of ${t.n}` : ""}${mode ? ` · chaser: ${modeLabel(mode)}` : ""}`;
      ctx.save();
      ctx.font = "12px system-ui, sans-serif";
      const w = ctx.measureText(text).width;
      ctx.fillStyle = "rgba(255,255,255,0.85)"; ctx.fillRect(4, 4, w + 10, 18);
      ctx.fillStyle = "#000"; ctx.textBaseline = "middle"; ctx.fillText(text, 9, 13);
      ctx.restore();
    }
    return readings;
  }
}
