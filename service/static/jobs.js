// The service's jobs, newest first (GET /v1/jobs), refreshed every 2 s while the page is
// visible: open one, cancel a queued or running one, delete a finished one.

const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);

function button(label, title, onClick, cls) {
  const b = document.createElement("button");
  b.type = "button";
  b.textContent = label;
  b.title = title;
  b.setAttribute("aria-label", title);
  if (cls) b.className = cls;
  b.addEventListener("click", onClick);
  return b;
}

function when(iso) {
  if (!iso) return "";
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return iso;
  const pad = (v) => String(v).padStart(2, "0");
  const today = new Date().toDateString() === d.toDateString();
  const time = `${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
  return today ? time : `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ${time}`;
}

export class JobsList {
  constructor(api, root, { onOpen, onError }) {
    this.api = api;
    this.body = root.querySelector("#jobs-body");
    this.note = root.querySelector("#jobs-note");
    this.more = root.querySelector("#jobs-more");
    this.onOpen = onOpen;
    this.onError = onError;
    this.limit = 50;
    this.current = null;
    this.timer = null;
    this.busy = false;
    this.more.addEventListener("click", () => { this.limit += 50; this.refresh(); });
    root.querySelector("#jobs-refresh").addEventListener("click", () => this.refresh());
    document.addEventListener("visibilitychange", () => { if (!document.hidden) this.refresh(); });
  }

  start() {
    this.refresh();
    clearInterval(this.timer);
    this.timer = setInterval(() => { if (!document.hidden) this.refresh(); }, 2000);
  }

  setCurrent(id) {
    this.current = id;
    for (const tr of this.body.rows) tr.classList.toggle("current", tr.dataset.id === id);
  }

  async refresh() {
    if (this.busy) return;
    this.busy = true;
    try {
      const page = await this.api.jobs(this.limit, 0);
      this.render(page);
    } catch (err) {
      this.note.textContent = `jobs: ${err.message}`;
    } finally { this.busy = false; }
  }

  render(page) {
    const rows = [];
    for (const job of page.jobs) {
      const tr = document.createElement("tr");
      tr.dataset.id = job.id;
      tr.dataset.status = job.status;
      if (job.id === this.current) tr.classList.add("current");
      const p = job.progress || { iteration: 0, max_iterations: 0 };
      const what = document.createElement("td");
      what.className = "job";
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = job.name || "unnamed";
      const meta = document.createElement("span");
      meta.className = "meta num";
      meta.textContent = `${job.id.slice(0, 8)} · seed ${job.seed} · ${when(job.created_at)}`;
      what.append(name, meta);
      const status = document.createElement("td");
      const badge = document.createElement("span");
      badge.className = `status status-${job.status}`;
      badge.textContent = job.status;
      const detail = document.createElement("span");
      detail.className = "meta num";
      detail.textContent = job.outcome ? `${job.outcome} · ${p.iteration}` : `${p.iteration} / ${p.max_iterations}`;
      status.append(badge, detail);
      if (job.error) status.title = job.error;
      tr.append(what, status);
      const actions = document.createElement("td");
      actions.className = "actions";
      actions.append(button("Open", `open job ${job.name} (${job.id.slice(0, 8)})`, () => this.onOpen(job.id)));
      if (!TERMINAL.has(job.status)) {
        actions.append(button("Cancel", `cancel job ${job.name} (${job.id.slice(0, 8)})`, () => this.cancel(job.id), "danger"));
      } else {
        actions.append(button("Delete", `delete job ${job.name} (${job.id.slice(0, 8)})`, () => this.remove(job.id), "quiet"));
      }
      tr.append(actions);
      rows.push(tr);
    }
    this.body.replaceChildren(...rows);
    this.note.textContent = page.total ? `${page.jobs.length} of ${page.total} jobs` : "no jobs yet";
    this.more.hidden = page.next_offset === null || page.next_offset === undefined;
  }

  async cancel(id) {
    try { await this.api.cancel(id); } catch (err) { this.onError(err); }
    this.refresh();
  }

  async remove(id) {
    try { await this.api.remove(id); } catch (err) { this.onError(err); }
    this.refresh();
  }
}
