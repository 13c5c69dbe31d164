// The service's public REST API and its Server-Sent Events, from the page.
//
// Every URL is relative to the page (`v1/jobs`, not `/v1/jobs`), so the viewer also works
// behind a proxy that serves the service under a path prefix.
//
// SSE is read with fetch() and a streaming body, not with EventSource: when the service has
// PATHCHASE_API_TOKEN set, /v1/jobs/{id}/events (like all of /v1) accepts the token only as an
// `Authorization: Bearer` header, which EventSource cannot send. The reader below follows the
// SSE format (event / data / id fields, comments, blank-line dispatch) and resumes a dropped
// stream with `Last-Event-ID`, as EventSource would.

const TOKEN_KEY = "pathchase.token";

/** An error answer of the API: `status` (0 when the server could not be reached) and the
 *  `items` of its `{"detail": [{"field", "message"}]}` body. */
export class ApiError extends Error {
  constructor(status, items, message) {
    super(message || (items && items.length ? items.map(errorText).join("; ") : `HTTP ${status}`));
    this.name = "ApiError";
    this.status = status;
    this.items = items || [];
  }
}

export function errorText(item) {
  return item.field ? `${item.field}: ${item.message}` : String(item.message);
}

export class Api {
  constructor(base = document.baseURI) {
    this.base = base;
    this.token = "";
    try { this.token = sessionStorage.getItem(TOKEN_KEY) || ""; } catch { /* storage disabled */ }
    this.onUnauthorized = null;
  }

  setToken(token) {
    this.token = (token || "").trim();
    try {
      if (this.token) sessionStorage.setItem(TOKEN_KEY, this.token); else sessionStorage.removeItem(TOKEN_KEY);
    } catch { /* storage disabled: the token lives as long as the page */ }
  }

  url(path) { return new URL(path, this.base).toString(); }

  headers(extra = {}) {
    const h = { Accept: "application/json", ...extra };
    if (this.token) h.Authorization = `Bearer ${this.token}`;
    return h;
  }

  /** One request; resolves to the parsed JSON (or null for 204), rejects with ApiError. */
  async request(method, path, { body, signal } = {}) {
    let res;
    const init = { method, headers: this.headers(body !== undefined ? { "Content-Type": "application/json" } : {}), signal };
    if (body !== undefined) init.body = typeof body === "string" ? body : JSON.stringify(body);
    try {
      res = await fetch(this.url(path), init);
    } catch (err) {
      if (err && err.name === "AbortError") throw err;
      throw new ApiError(0, [], `cannot reach the service (${err && err.message ? err.message : err})`);
    }
    if (res.status === 204) return null;
    const text = await res.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch { data = null; }
    if (!res.ok) {
      const items = data && Array.isArray(data.detail) ? data.detail
        : [{ field: null, message: data && typeof data.detail === "string" ? data.detail : `HTTP ${res.status} ${res.statusText}` }];
      const err = new ApiError(res.status, items);
      // 429 / 503 say when to come back (seconds); null when they do not
      const after = Number(res.headers.get("Retry-After"));
      err.retryAfter = Number.isFinite(after) && after >= 0 ? after : null;
      if (res.status === 401 && this.onUnauthorized) this.onUnauthorized(err);
      throw err;
    }
    if (data === null && text) throw new ApiError(res.status, [], "the answer is not JSON: is this a pathchase service?");
    return data;
  }

  scenarios() { return this.request("GET", "v1/scenarios"); }
  scenario(name) { return this.request("GET", `v1/scenarios/${encodeURIComponent(name)}`); }
  submit(docText) { return this.request("POST", "v1/jobs", { body: docText }); }
  job(id) { return this.request("GET", `v1/jobs/${id}`); }
  jobs(limit = 50, offset = 0) { return this.request("GET", `v1/jobs?limit=${limit}&offset=${offset}`); }
  result(id) { return this.request("GET", `v1/jobs/${id}/result`); }
  cancel(id) { return this.request("POST", `v1/jobs/${id}/cancel`); }
  remove(id) { return this.request("DELETE", `v1/jobs/${id}`); }
  sweeps(limit = 50, offset = 0) { return this.request("GET", `v1/sweeps?limit=${limit}&offset=${offset}`); }
  sweep(id) { return this.request("GET", `v1/sweeps/${id}`); }
  sweepRows(id) { return this.request("GET", `v1/sweeps/${id}/rows`); }
  sweepRuns(id) { return this.request("GET", `v1/sweeps/${id}/runs`); }
  /** A sweep run's full result. A worker computes it on first request: while that takes long
   *  the service answers 503 (or 429 when its queue is full) with Retry-After, so ask again then,
   *  a few times, before giving up with that error. */
  async sweepRunResult(id, index, { tries = 6 } = {}) {
    for (let attempt = 1; ; attempt++) {
      try {
        return await this.request("GET", `v1/sweeps/${id}/runs/${index}/result`);
      } catch (err) {
        const busy = err instanceof ApiError && (err.status === 503 || err.status === 429);
        if (!busy || attempt >= tries) throw err;
        await new Promise((resolve) => setTimeout(resolve, 1000 * Math.min(30, err.retryAfter ?? 2)));
      }
    }
  }

  /** The sweep's runs as the API's CSV (`Accept: text/csv`), as a Blob. */
  async sweepCsv(id) {
    let res;
    try {
      res = await fetch(this.url(`v1/sweeps/${id}/runs`), { headers: this.headers({ Accept: "text/csv" }) });
    } catch (err) {
      throw new ApiError(0, [], `cannot reach the service (${err && err.message ? err.message : err})`);
    }
    if (!res.ok) {
      const err = new ApiError(res.status, [{ field: null, message: `HTTP ${res.status} ${res.statusText}` }]);
      if (res.status === 401 && this.onUnauthorized) this.onUnauthorized(err);
      throw err;
    }
    return res.blob();
  }
  async openapi() {
    const res = await fetch(this.url("openapi.json"), { headers: { Accept: "application/json" } });
    if (!res.ok) throw new ApiError(res.status, [], "no OpenAPI document");
    return res.json();
  }

  /**
   * Follow a job's event stream: `onProgress(data, id)` for every `progress` event (a late
   * connection gets every iteration so far first), then `onEnd(data)` once. A dropped
   * connection is resumed after the last id seen. Returns a function that stops it.
   */
  follow(id, handlers) { return this.events(`v1/jobs/${id}/events`, handlers); }

  /** Follow a sweep's event stream (`progress` when its counts change, then `end`), as `follow`. */
  followSweep(id, handlers) { return this.events(`v1/sweeps/${id}/events`, handlers); }

  events(path, { onProgress, onEnd, onError, onRetry }) {
    const ctrl = new AbortController();
    let lastId = null;
    let done = false;
    let delay = 500;

    const dispatch = (ev) => {
      if (ev.id !== null) lastId = ev.id;
      if (ev.event === "progress") {
        onProgress(JSON.parse(ev.data), ev.id);
      } else if (ev.event === "end") {
        done = true;
        ctrl.abort();
        onEnd(JSON.parse(ev.data));
      }
    };

    const connect = async () => {
      while (!done && !ctrl.signal.aborted) {
        const headers = this.headers({ Accept: "text/event-stream" });
        if (lastId !== null) headers["Last-Event-ID"] = lastId;
        let res;
        try {
          res = await fetch(this.url(path), { headers, signal: ctrl.signal, cache: "no-store" });
        } catch (err) {
          if (ctrl.signal.aborted) return;
          if (onRetry) onRetry(err);
          await sleep(delay, ctrl.signal); delay = Math.min(5000, delay * 2);
          continue;
        }
        if (!res.ok) {
          let items = [];
          try { const body = await res.json(); items = body.detail || []; } catch { /* not JSON */ }
          const err = new ApiError(res.status, items);
          if (res.status === 401 && this.onUnauthorized) this.onUnauthorized(err);
          if (res.status >= 500 || res.status === 429) { await sleep(delay, ctrl.signal); delay = Math.min(5000, delay * 2); continue; }
          done = true;
          if (onError) onError(err);
          return;
        }
        delay = 500;
        try {
          await readEvents(res.body, dispatch);
        } catch (err) {
          if (ctrl.signal.aborted) return;
          if (err instanceof SyntaxError) { done = true; if (onError) onError(err); return; }
          if (onRetry) onRetry(err);
        }
        if (!done && !ctrl.signal.aborted) await sleep(delay, ctrl.signal);  // closed early: resume
      }
    };
    connect();
    return () => { done = true; ctrl.abort(); };
  }
}

function sleep(ms, signal) {
  return new Promise((resolve) => {
    const t = setTimeout(resolve, ms);
    if (signal) signal.addEventListener("abort", () => { clearTimeout(t); resolve(); }, { once: true });
  });
}

/** Parse a text/event-stream body, calling `dispatch({event, data, id})` per event. */
export async function readEvents(body, dispatch) {
  const reader = body.getReader();
  const decoder = new TextDecoder("utf-8");
  let buf = "";
  let ev = { event: "message", data: [], id: null };
  const line = (s) => {
    if (s === "") {
      if (ev.data.length) dispatch({ event: ev.event, data: ev.data.join("\n"), id: ev.id });
      ev = { event: "message", data: [], id: ev.id };
      return;
    }
    if (s[0] === ":") return;  // comment (keep-alive)
    const i = s.indexOf(":");
    const field = i < 0 ? s : s.slice(0, i);
    let value = i < 0 ? "" : s.slice(i + 1);
    if (value[0] === " ") value = value.slice(1);
    if (field === "event") ev.event = value;
    else if (field === "data") ev.data.push(value);
    else if (field === "id") ev.id = value;
  };
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buf += decoder.decode(value, { stream: true });
    let start = 0;
    for (;;) {
      const m = /\r\n|\r|\n/g;
      m.lastIndex = start;
      const hit = m.exec(buf);
      if (!hit) break;
      // a lone "\r" at the very end may be the first half of "\r\n": wait for more
      if (hit[0] === "\r" && hit.index === buf.length - 1) break;
      line(buf.slice(start, hit.index));
      start = hit.index + hit[0].length;
    }
    buf = buf.slice(start);
  }
}
