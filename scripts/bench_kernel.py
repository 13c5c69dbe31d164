#!/usr/bin/env python3
"""The PSO–BA kernel alone (issue 23): its time per pick and its draws', on the picks of the
paper chase, and how much of a short run and of a paper iteration they are.

It records every pick the paper chase makes (both robots: the kernel's arguments, the draws
among them), then times the kernel over all of them, ``--rounds`` times, and the draws (one
``Generator.random`` fill of the pick's 13,090 numbers, as the planner makes it) as many times.
With ``--old CHECKOUT`` it loads that checkout's ``planner_core/paper/optimiser.py`` beside this
one's, checks that both kernels give the same answers on every recorded pick, and alternates
the two round by round (CPU time of this process, one core: run it under ``taskset -c 0``).

    .venv/bin/python scripts/bench_kernel.py [--rounds 30] [--old /path/to/older/checkout]

The floor it prints: a short run (the paper scenario, ``max_iterations`` 10) is 20 picks, a
paper iteration about 1.9; whatever else a run does comes on top of the kernel and its draws.
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def record_picks() -> tuple[list[tuple[list[Any], tuple[float, float, float]]], int]:
    """Every paper-fitness kernel call of the paper chase (arguments copied, answer), and the
    chase's iterations."""
    import planner_core.paper.optimiser as O
    from planner_core import parse_scenario, run, scenarios

    calls: list[tuple[list[Any], tuple[float, float, float]]] = []
    kernel = O._KERNELS[O.FITNESS_PAPER]

    def spy(*args: Any) -> tuple[float, float, float]:
        out = kernel(*args)
        calls.append(([a.copy() if isinstance(a, np.ndarray) else a for a in args], out))
        return out

    O._KERNELS[O.FITNESS_PAPER] = spy
    try:
        result = run(parse_scenario(copy.deepcopy(scenarios.get("paper"))))
    finally:
        O._KERNELS[O.FITNESS_PAPER] = kernel
    return calls, result.iterations


def load_optimiser(checkout: Path) -> Any:
    """``planner_core/paper/optimiser.py`` of ``checkout`` as a module of its own (its kernels
    compiled beside this checkout's; it imports the rest of planner_core from this one)."""
    paths = [checkout / "planner_core" / "paper" / "optimiser.py", checkout / "planner_core" / "optimiser.py"]
    path = next((p for p in paths if p.is_file()), None)
    spec = importlib.util.spec_from_file_location("optimiser_old", path) if path is not None else None
    if spec is None or spec.loader is None:
        raise SystemExit(f"--old: no optimiser module in {checkout} (looked for {', '.join(map(str, paths))})")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def time_kernel(kernel: Any, calls: list[tuple[list[Any], Any]]) -> float:
    """CPU µs per pick over all the recorded picks."""
    t = time.process_time()
    for args, _ in calls:
        kernel(*args)
    return (time.process_time() - t) / len(calls) * 1e6


def time_draws(size: int, n: int) -> float:
    """CPU µs per pick's draws: ``Generator.random(out=...)`` of ``size`` numbers, ``n`` times."""
    rng = np.random.default_rng(0)
    buf = np.empty(size)
    t = time.process_time()
    for _ in range(n):
        rng.random(out=buf)
    return (time.process_time() - t) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--old", type=Path, help="An older checkout whose kernel to time beside this one.")
    args = ap.parse_args()

    import planner_core.paper.optimiser as O

    calls, iterations = record_picks()
    kernels = {"new": O._KERNELS[O.FITNESS_PAPER]}
    if args.old is not None:
        kernels["old"] = load_optimiser(args.old)._KERNELS[O.FITNESS_PAPER]
    for name, kernel in kernels.items():
        try:
            differ = sum(kernel(*a) != out for a, out in calls)
        except TypeError as exc:  # an older kernel with other arguments: not comparable pick by pick
            raise SystemExit(f"{name}: its kernel takes other arguments ({exc}); use scripts/bench_speed.py --old") from None
        print(f"{name}: {differ} of {len(calls)} recorded picks answered differently")
        time_kernel(kernel, calls[:5])  # compiled or loaded before timing
    size = O._layout(O.PsoBaConfig()).size
    times: dict[str, list[float]] = {name: [] for name in kernels}
    draws: list[float] = []
    for _ in range(args.rounds):
        for name, kernel in kernels.items():  # alternating, round by round
            times[name].append(time_kernel(kernel, calls))
        draws.append(time_draws(size, len(calls)))
    per_iteration = len(calls) / iterations
    d = statistics.median(draws)
    print(f"paper chase: {len(calls)} picks in {iterations} iterations ({per_iteration:.2f} per iteration); "
          f"draws {d:.1f} µs per pick ({size} numbers)")
    for name, ts in times.items():
        k = statistics.median(ts)
        print(f"{name}: kernel {min(ts):.1f} / {k:.1f} µs per pick (fastest / median of {args.rounds}); "
              f"kernel + draws: {20 * (k + d) / 1e3:.2f} ms per short run (20 picks), "
              f"{per_iteration * (k + d) / 1e3:.3f} ms per paper iteration")
    if "old" in times:
        print(f"old / new kernel: {statistics.median(times['old']) / statistics.median(times['new']):.3f}")


if __name__ == "__main__":
    main()
