// Compose a scenario: a built-in one, an uploaded or pasted document, and a form over its main
// fields and the chaser's planner settings. The JSON text is the document that is submitted;
// the form is a view of it (editing a field rewrites the text, editing the text refills the
// form). The API's 422 errors are shown next to the field their dotted path names.

import { errorText } from "./api.js";

// Shown first where the chosen planner has them; its other settings go under "more". The
// algorithms and their settings come from GET /v1/planners (built-ins and plugins alike).
const MAIN_PLANNER = ["knowledge", "aim", "w1", "w2", "pso_particles", "pso_iterations", "ba_bats", "ba_iterations", "ds", "n_sensors", "sensing_range"];

const BASICS = [
  { path: "name", label: "Name", kind: "text" },
  { path: "seed", label: "Seed", kind: "int", placeholder: "0" },
  { path: "max_iterations", label: "Max iterations", kind: "int", placeholder: "1000" },
  { path: "capture_radius", label: "Capture radius", kind: "num", placeholder: "2.0" },
];
const ROBOTS = [
  { path: "target.start", label: "Target start", kind: "point" },
  { path: "target.goal", label: "Target goal", kind: "point" },
  { path: "target.step", label: "Target step", kind: "num" },
  { path: "chaser.start", label: "Chaser start", kind: "point" },
  { path: "chaser.step", label: "Chaser step", kind: "num" },
];
const ROOM = [
  { path: "room.xmin", label: "x min", kind: "num" },
  { path: "room.ymin", label: "y min", kind: "num" },
  { path: "room.xmax", label: "x max", kind: "num" },
  { path: "room.ymax", label: "y max", kind: "num" },
];

export function domId(path, prefix = "f-") { return prefix + path.replace(/[^A-Za-z0-9]/g, "_"); }

function getPath(doc, path) {
  let v = doc;
  for (const part of path.split(".")) { if (v === null || typeof v !== "object") return undefined; v = v[part]; }
  return v;
}

function setPath(doc, path, value) {
  const parts = path.split(".");
  let v = doc;
  for (const part of parts.slice(0, -1)) {
    if (v[part] === null || typeof v[part] !== "object" || Array.isArray(v[part])) v[part] = {};
    v = v[part];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) {
    delete v[last];
    if (parts.length === 2 && (parts[0] === "planner" || parts[0] === "target_planner") && !Object.keys(v).length) delete doc[parts[0]];
  } else v[last] = value;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "text") e.textContent = v; else if (k === "class") e.className = v; else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) if (c) e.append(c);
  return e;
}

/** The shortest path of an error that names an input on the page, else null. */
export function fieldFor(path, known) {
  let p = path || "";
  while (p) {
    if (known.has(p)) return p;
    const m = /^(.*)(\[\d+\]|\.[^.[\]]+)$/.exec(p);
    if (!m) break;
    p = m[1];
  }
  return null;
}

export class Composer {
  constructor(api, root, { onChange, onSubmit, onError }) {
    this.api = api;
    this.root = root;
    this.onChange = onChange;
    this.onSubmit = onSubmit;
    this.onError = onError;
    this.doc = null;
    this.fields = new Map();   // path -> {spec, inputs: [..], box, err}
    this.form = root.querySelector("#compose");
    this.text = root.querySelector("#scenario-json");
    this.builtin = root.querySelector("#builtin");
    this.upload = root.querySelector("#upload");
    this.summary = root.querySelector("#compose-errors");
    this.catalogue = null;     // GET /v1/planners
    this.builtFor = null;      // the algorithm the planner form shows the settings of

    this.build(root.querySelector("#fields-basics"), BASICS);
    this.build(root.querySelector("#fields-room"), ROOM);
    this.build(root.querySelector("#fields-robots"), ROBOTS);
    this.register("document", { path: "document" }, [this.text], root.querySelector("#box-document"));
    this.register("planner", { path: "planner" }, [], root.querySelector("#fs-planner"));
    this.register("target_planner", { path: "target_planner" }, [], root.querySelector("#fs-target-planner"));
    this.buildPlanner();

    this.timer = null;
    this.text.addEventListener("input", () => {
      clearTimeout(this.timer);
      this.timer = setTimeout(() => this.readText(), 250);
    });
    this.text.addEventListener("change", () => { clearTimeout(this.timer); this.readText(); });
    this.builtin.addEventListener("change", () => { if (this.builtin.value) this.loadBuiltin(this.builtin.value); });
    this.upload.addEventListener("change", async () => {
      const file = this.upload.files && this.upload.files[0];
      if (!file) return;
      this.text.value = await file.text();
      this.builtin.value = "";
      this.readText();
    });
    this.form.addEventListener("submit", (e) => { e.preventDefault(); this.submit(); });
  }

  /** Tell the page (a preview that cannot be drawn must never stop a submission). */
  changed() {
    try { this.onChange(this.doc); } catch (err) { console.warn("preview:", err); }
  }

  /** The algorithms and each one's settings (defaults, bounds, descriptions) from the service. */
  async loadSchema() {
    try { this.catalogue = await this.api.planners(); } catch { this.catalogue = null; }
    this.buildPlanner();
    if (this.doc) this.fill();
  }

  algorithm() {
    const a = this.doc && this.doc.planner && this.doc.planner.algorithm;
    return typeof a === "string" ? ((this.catalogue && this.catalogue.aliases[a]) || a) : "pso-ba";
  }

  /** The common settings and those of the planner named ``algorithm`` (null: not known). */
  plannerSchema(algorithm) {
    if (!this.catalogue) return null;
    const info = this.catalogue.planners.find((p) => p.name === algorithm);
    return { ...this.catalogue.common_settings, ...(info ? info.settings : {}) };
  }

  /** After the algorithm changed: drop the settings the new planner does not have (the service
   * refuses a setting of another planner), then show the new planner's. */
  switchPlanner() {
    const schema = this.plannerSchema(this.algorithm());
    if (schema && this.doc && this.doc.planner && typeof this.doc.planner === "object") {
      for (const name of Object.keys(this.doc.planner)) if (!(name in schema)) delete this.doc.planner[name];
      this.text.value = JSON.stringify(this.doc, null, 2);
    }
    this.buildPlanner();
    this.fill();
  }

  async loadBuiltins(preferred) {
    const list = await this.api.scenarios();
    this.builtin.replaceChildren(el("option", { value: "", text: "— choose —" }));
    for (const s of list) this.builtin.append(el("option", { value: s.name, title: s.description, text: `${s.name}: ${s.description}` }));
    const name = list.some((s) => s.name === preferred) ? preferred : (list[0] && list[0].name);
    if (name && !this.doc) { this.builtin.value = name; await this.loadBuiltin(name); }
  }

  async loadBuiltin(name) {
    try {
      const doc = await this.api.scenario(name);
      this.setDocument(doc);
    } catch (err) { this.onError(err); }
  }

  setDocument(doc) {
    this.doc = doc;
    this.text.value = JSON.stringify(doc, null, 2);
    this.clearErrors();
    this.fill();
    this.changed();
  }

  readText() {
    this.clearError("document");
    let doc;
    try { doc = JSON.parse(this.text.value); } catch (err) {
      this.showError("document", `not valid JSON: ${err.message}`);
      return false;
    }
    if (!doc || typeof doc !== "object" || Array.isArray(doc)) { this.showError("document", "a scenario is a JSON object"); return false; }
    this.doc = doc;
    this.fill();
    this.changed();
    return true;
  }

  register(path, spec, inputs, box) {
    const err = el("p", { class: "field-error", id: domId(path, "err-"), role: "alert", hidden: true });
    box.append(err);
    box.dataset.field = path;
    for (const i of inputs) {
      const prev = i.getAttribute("aria-describedby");
      i.setAttribute("aria-describedby", prev ? `${prev} ${err.id}` : err.id);
    }
    this.fields.set(path, { spec, inputs, box, err });
  }

  build(container, specs) {
    container.replaceChildren();
    for (const spec of specs) {
      const id = domId(spec.path);
      const box = el("div", { class: `field field-${spec.kind}` });
      let inputs;
      if (spec.kind === "point") {
        const x = el("input", { id: `${id}-x`, type: "number", step: "any", inputmode: "decimal", "aria-label": `${spec.label} x`, placeholder: "x" });
        const y = el("input", { id: `${id}-y`, type: "number", step: "any", inputmode: "decimal", "aria-label": `${spec.label} y`, placeholder: "y" });
        box.append(el("label", { for: `${id}-x`, text: spec.label }), el("span", { class: "pair" }, x, y));
        inputs = [x, y];
      } else if (spec.kind === "select") {
        const s = el("select", { id });
        s.append(el("option", { value: "", text: spec.placeholder || "default" }));
        for (const o of spec.options) s.append(el("option", { value: o, text: o }));
        box.append(el("label", { for: id, text: spec.label }), s);
        inputs = [s];
      } else if (spec.kind === "bool") {
        const s = el("select", { id });
        s.append(el("option", { value: "", text: `default (${spec.placeholder})` }), el("option", { value: "true", text: "true" }), el("option", { value: "false", text: "false" }));
        box.append(el("label", { for: id, text: spec.label }), s);
        inputs = [s];
      } else {
        const attrs = { id, type: spec.kind === "text" || spec.kind === "json" ? "text" : "number", placeholder: spec.placeholder || "" };
        if (spec.kind === "json") { attrs.spellcheck = "false"; } else if (spec.kind !== "text") { attrs.step = spec.kind === "int" ? "1" : "any"; attrs.inputmode = spec.kind === "int" ? "numeric" : "decimal"; }
        const i = el("input", attrs);
        box.append(el("label", { for: id, text: spec.label }), i);
        inputs = [i];
      }
      if (spec.title) { box.title = spec.title; }
      container.append(box);
      this.register(spec.path, spec, inputs, box);
      for (const i of inputs) i.addEventListener("input", () => this.fromForm(spec.path));
    }
  }

  buildPlanner() {
    for (const [path, f] of [...this.fields]) if (/^(target_)?planner\./.test(path)) { f.err.remove(); this.fields.delete(path); }
    const current = this.algorithm();
    const schema = this.plannerSchema(current);
    this.builtFor = current;
    const usable = this.catalogue ? this.catalogue.planners.filter((p) => !p.error).map((p) => p.name) : [];
    const algos = usable.length ? usable : [current];
    const spec = (name) => {
      const p = schema ? schema[name] : null;
      // a list or a nested model of a plugin's settings is edited as JSON text
      const kind = name === "algorithm" || (p && p.enum) ? "select" : p && p.type === "boolean" ? "bool" : p && p.type === "integer" ? "int"
        : p && (p.type === "array" || p.type === "object") ? "json" : "num";
      const dflt = p && p.default !== undefined ? (kind === "json" ? JSON.stringify(p.default) : String(p.default)) : "";
      const bounds = p ? [p.minimum !== undefined ? `≥ ${p.minimum}` : p.exclusiveMinimum !== undefined ? `> ${p.exclusiveMinimum}` : "",
        p.maximum !== undefined ? `≤ ${p.maximum}` : p.exclusiveMaximum !== undefined ? `< ${p.exclusiveMaximum}` : ""].filter(Boolean).join(", ") : "";
      return {
        path: `planner.${name}`, label: name, kind, options: name === "algorithm" ? algos : (p && p.enum) || [],
        placeholder: name === "algorithm" ? `${dflt || "pso-ba"} (default)` : dflt,
        title: p ? `${p.description || ""}${bounds ? ` [${bounds}]` : ""}${dflt ? ` Default ${dflt}.` : ""}` : "",
      };
    };
    const rest = schema ? Object.keys(schema).filter((n) => n !== "algorithm" && !MAIN_PLANNER.includes(n)) : [];
    const main = schema ? MAIN_PLANNER.filter((n) => n in schema) : [];
    this.build(this.root.querySelector("#fields-planner"), ["algorithm", ...main].map(spec));
    this.build(this.root.querySelector("#fields-planner-more"), rest.map(spec));
    this.root.querySelector("#more-planner").hidden = !rest.length;
    this.build(this.root.querySelector("#fields-target-planner"), [{ ...spec("algorithm"), path: "target_planner.algorithm", label: "algorithm" }]);
  }

  /** Form values from the document. */
  fill() {
    if (this.catalogue && this.builtFor !== this.algorithm()) { this.buildPlanner(); }
    for (const [path, f] of this.fields) {
      if (!f.spec.kind) continue;
      const v = getPath(this.doc, path);
      if (f.spec.kind === "point") {
        f.inputs[0].value = Array.isArray(v) && v.length > 0 ? String(v[0]) : "";
        f.inputs[1].value = Array.isArray(v) && v.length > 1 ? String(v[1]) : "";
      } else if (f.spec.kind === "select" && v !== undefined && !f.spec.options.includes(v)) {
        f.inputs[0].value = "";  // an unknown value stays in the JSON (the API will say so)
      } else if (f.spec.kind === "json") {
        f.inputs[0].value = v === undefined ? "" : JSON.stringify(v);
      } else {
        f.inputs[0].value = v === undefined || v === null ? "" : String(v);
      }
    }
  }

  /** The document from one edited field, then the text from the document. */
  fromForm(path) {
    if (!this.doc && !this.readText()) return;
    const f = this.fields.get(path);
    const num = (input) => (input.value.trim() === "" ? undefined : Number(input.value));
    let value;
    if (f.spec.kind === "point") {
      const x = num(f.inputs[0]), y = num(f.inputs[1]);
      value = x === undefined && y === undefined ? undefined : [x === undefined ? 0 : x, y === undefined ? 0 : y];
    } else if (f.spec.kind === "int" || f.spec.kind === "num") value = num(f.inputs[0]);
    else if (f.spec.kind === "json") {
      const text = f.inputs[0].value.trim();
      try { value = text === "" ? undefined : JSON.parse(text); } catch (err) { this.showError(path, `not valid JSON: ${err.message}`); return; }
    } else if (f.spec.kind === "bool") value = f.inputs[0].value === "" ? undefined : f.inputs[0].value === "true";
    else value = f.inputs[0].value === "" ? undefined : f.inputs[0].value;
    if (typeof value === "number" && !Number.isFinite(value)) { this.showError(path, "not a number"); return; }
    setPath(this.doc, path, value);
    this.clearError(path);
    this.text.value = JSON.stringify(this.doc, null, 2);
    if (path === "planner.algorithm") this.switchPlanner();
    this.changed();
  }

  clearError(path) {
    const f = this.fields.get(path);
    if (!f) return;
    f.err.hidden = true; f.err.textContent = "";
    f.box.classList.remove("invalid");
    for (const i of f.inputs) i.removeAttribute("aria-invalid");
  }

  clearErrors() {
    for (const path of this.fields.keys()) this.clearError(path);
    this.summary.hidden = true; this.summary.textContent = "";
  }

  showError(path, message) {
    const f = this.fields.get(path);
    const line = el("span", { text: message });
    if (!f.err.hidden) f.err.append(el("br"));
    f.err.append(line);
    f.err.hidden = false;
    f.box.classList.add("invalid");
    for (const i of f.inputs) i.setAttribute("aria-invalid", "true");
    const details = f.box.closest("details");
    if (details) details.open = true;
  }

  /** The API's 422 items, each next to its field (or the JSON text when no field shows it). */
  showErrors(items) {
    this.clearErrors();
    const known = new Set(this.fields.keys());
    let first = null;
    for (const item of items) {
      const path = fieldFor(item.field || "", known) || "document";
      this.showError(path, path === item.field ? item.message : errorText(item));
      if (!first) first = path;
    }
    this.summary.textContent = `The service refused the scenario: ${items.length} error${items.length === 1 ? "" : "s"} (shown next to ${items.length === 1 ? "the field" : "the fields"}).`;
    this.summary.hidden = false;
    const f = this.fields.get(first);
    if (f && f.inputs[0]) f.inputs[0].focus({ preventScroll: false });
  }

  async submit() {
    clearTimeout(this.timer);  // the text is read now: a pending re-read would clear the answer's errors
    if (!this.readText()) { this.text.focus(); return; }
    this.clearErrors();
    // the text as it stands, not re-serialised: JSON.parse rounds integers beyond 2^53 (a seed)
    await this.onSubmit(this.doc, this.text.value);
  }
}
