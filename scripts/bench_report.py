"""Regenerate the documentation's bench report (``docs/results/report.md`` and its plots) from
bench runs.

    .venv/bin/python scripts/bench_report.py --count 2 --planners pso-ba,visibility,predictive
    .venv/bin/python scripts/bench_report.py --suites random --count 60 --jobs 2      # the full random suite
    .venv/bin/python scripts/bench_report.py --runs-dir /tmp/bench --reuse            # re-plot earlier runs
    .venv/bin/python scripts/bench_report.py --suites barn --count 5 --reuse          # add a suite, keep the others' runs

Each suite is run by ``pathchase bench --suite S --json --out RUNS_DIR/S`` (the same code and
rows as a user's bench; ``--reuse`` reads a suite's ``rows.json`` / ``runs.json`` when they are
there already). The page gets: when, on what machine and at which commit the runs were made,
the exact command, one table of rows per suite, and two plots per suite (committed under
``docs/results/img``): the capture ratio's distribution per planner (one box per planner and
knowledge value) and the CPU time per iteration per planner.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SUITES = ("random", "movingai", "barn")


def git_commit() -> str:
    """The checkout's commit, with ``+local changes`` when the tree differs from it."""
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" + local changes" if dirty else "")


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def bench_command(suite: str, args: argparse.Namespace, out: Path) -> list[str]:
    cmd = ["pathchase", "bench", "--suite", suite, "--local", "--json", "--jobs", str(args.jobs), "--out", str(out)]
    if args.count is not None:
        cmd += ["--count", str(args.count)]
    for flag in ("planners", "knowledge", "aim", "seed"):
        value = getattr(args, flag)
        if value is not None:
            cmd += [f"--{flag}", str(value)]
    return cmd


def run_suite(suite: str, args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[dict[str, Any]], float]:
    """(rows, runs, seconds) of one suite, run now or read back with ``--reuse`` (the command
    that made them is kept beside them, ``command``, for the page)."""
    out = Path(args.runs_dir) / suite
    if not (args.reuse and (out / "rows.json").is_file() and (out / "runs.json").is_file()):
        cmd = bench_command(suite, args, out)
        exe = str(Path(sys.executable).parent / "pathchase")
        start = dt.datetime.now()
        r = subprocess.run([exe, *cmd[1:]], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"{shlex.join(cmd)} exited {r.returncode}:\n{r.stderr[-3000:]}")
        (out / "seconds").write_text(f"{(dt.datetime.now() - start).total_seconds():.1f}")
        (out / "command").write_text(shlex.join(cmd))
        (out / "commit").write_text(git_commit())
        (out / "when").write_text(start.astimezone(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"))
    seconds = float((out / "seconds").read_text()) if (out / "seconds").is_file() else float("nan")
    return json.loads((out / "rows.json").read_text()), json.loads((out / "runs.json").read_text()), seconds


def plots(suite: str, runs: list[dict[str, Any]], img: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    planners = list(dict.fromkeys(r["planner"] for r in runs))
    knowledge = list(dict.fromkeys(r["knowledge"] for r in runs))
    written = []
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(planners) * len(knowledge)), 4.2))
    labels, data = [], []
    for p in planners:
        for k in knowledge:
            vals = [r["capture_ratio"] for r in runs if r["planner"] == p and r["knowledge"] == k and r["capture_ratio"] is not None]
            labels.append(f"{p}\n{k}")
            data.append(vals if vals else [float("nan")])
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=35, fontsize=7)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("capture iteration / hindsight bound")
    ax.set_title(f"{suite}: capture ratio per planner and knowledge (captured runs)")
    fig.tight_layout()
    path = img / f"{suite}_capture_ratio.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)

    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(planners)), 4.0))
    data = [[r["cpu_iteration_ms"] for r in runs if r["planner"] == p and r.get("cpu_iteration_ms") is not None] or [float("nan")]
            for p in planners]
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(planners) + 1), planners, rotation=30, fontsize=8)
    ax.set_ylabel("CPU ms per iteration (both robots)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{suite}: cost per iteration")
    fig.tight_layout()
    path = img / f"{suite}_cost.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)
    return written


def page(results: dict[str, tuple[list[dict[str, Any]], list[dict[str, Any]], float]], args: argparse.Namespace, page_path: Path,
         images: dict[str, list[Path]]) -> str:
    from clients.bench import information_note, markdown_table

    # the command that makes these runs afresh (--reuse only re-reads them from --runs-dir)
    shown, skip = [], False
    for a in sys.argv[1:]:
        if skip or a == "--reuse":
            skip = False
            continue
        if a == "--note":
            skip = True
            continue
        if not a.startswith("--note="):
            shown.append(a)
    argv = shlex.join(shown)
    lines = [
        "# Bench report",
        "",
        "Written by `scripts/bench_report.py` from the bench runs below; regenerate it with",
        "",
        "```sh {.skip}",
        f".venv/bin/python scripts/bench_report.py {argv}".rstrip(),
        "```",
        "",
        f"- **Written**: {dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}, at commit `{git_commit()}`",
        f"- **Machine**: {machine()}",
        f"- **Runs**: {sum(len(r[1]) for r in results.values())} chases, `--jobs {args.jobs}`; each suite says when and at which commit it ran",
        *([f"- **Note**: {args.note}"] if args.note else []),
        "",
        "What the columns mean, and the full-size tables, are on the [results page](../results.md). The capture",
        "ratio is the capture iteration over the hindsight lower bound (1.0 is perfect); compare costs by",
        "`cpu ms / iter`, the CPU time of the process running the chase, which a loaded machine disturbs far",
        "less than wall time.",
        "",
    ]
    for suite, (rows, runs, seconds) in results.items():
        collisions = sum(r["collisions"] for r in runs)
        made_by = Path(args.runs_dir) / suite / "command"
        command = made_by.read_text() if made_by.is_file() else shlex.join(bench_command(suite, args, Path(args.runs_dir) / suite))
        meta = {k: (Path(args.runs_dir) / suite / k) for k in ("when", "commit")}
        ran = ", ".join(f"{k} {m.read_text().strip()}" for k, m in meta.items() if m.is_file())
        lines += [f"## `{suite}`", "",
                  f"{len(rows)} rows, {len(runs)} runs in {seconds:.0f} s ({ran or 'when and commit not recorded'}); "
                  f"chaser collisions {collisions} (recounted). "
                  f"Command: `{command}`.", "",
                  markdown_table(rows), "", information_note(rows), ""]
        for img in images[suite]:
            rel = os.path.relpath(img, page_path.parent)
            lines += [f"![{img.stem.replace('_', ' ')}]({rel})", ""]
    # the page names no path outside the repository: the runs' folder as the reader's own
    return "\n".join(lines).replace(str(REPO) + os.sep, "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suites", default=",".join(SUITES), help="comma-separated suites (default: random,movingai,barn)")
    ap.add_argument("--count", type=int, default=None, help="bench --count (default: each suite's own)")
    ap.add_argument("--planners", default=None, help="bench --planners (default: all)")
    ap.add_argument("--knowledge", default="sensors,map", help="bench --knowledge (default: sensors,map)")
    ap.add_argument("--aim", default=None, help="bench --aim (default: target)")
    ap.add_argument("--seed", type=int, default=None, help="bench --seed")
    ap.add_argument("--jobs", type=int, default=2, help="bench --jobs (default: 2)")
    ap.add_argument("--runs-dir", default=str(REPO / "out" / "bench-report"), help="where the bench runs go (default: out/bench-report)")
    ap.add_argument("--reuse", action="store_true", help="read a suite's earlier runs from --runs-dir instead of running it")
    ap.add_argument("--note", default=None, help="a line for the page, e.g. what else loaded the machine")
    ap.add_argument("--page", default=str(REPO / "docs" / "results" / "report.md"), help="the page to write")
    args = ap.parse_args(argv)
    suites = [s.strip() for s in args.suites.split(",") if s.strip()]
    unknown = [s for s in suites if s not in SUITES]
    if unknown:
        ap.error(f"--suites: unknown {', '.join(unknown)} (choose from {', '.join(SUITES)})")
    page_path = Path(args.page).resolve()
    img = page_path.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    results = {s: run_suite(s, args) for s in suites}
    images = {s: plots(s, results[s][1], img) for s in suites}
    page_path.write_text(page(results, args, page_path, images), encoding="utf-8")
    print(page_path)
    for s in suites:
        for p in images[s]:
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
