"""``warm_up()`` compiles every kernel a run needs: after it, no chase makes numba compile a new
specialisation. The service and the container image call it before the first job, so a kernel
it misses (one called with other argument types: a read-only or non-contiguous array, an int
where a float was warmed) costs the first job that reaches it a JIT of seconds, and misses the
image's baked cache."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from conftest import REPO

# In a fresh interpreter, so that the signatures other tests compiled do not hide a missing one.
PROBE = textwrap.dedent("""
    import json, sys
    from numba.core.dispatcher import Dispatcher
    import planner_core
    from planner_core.planners import registry
    from planner_core.simulation.loop import run
    from planner_core.suites import generators, scenarios

    def dispatchers():
        found = {}
        for name, mod in list(sys.modules.items()):
            if not name.startswith("planner_core"):
                continue
            for attr, value in vars(mod).items():
                values = value.items() if isinstance(value, dict) else [(attr, value)]
                for key, v in values:
                    if isinstance(v, Dispatcher):
                        found[f"{name}.{attr}[{key}]"] = v
        return found

    registry.warm_up()
    warmed = {k: len(d.signatures) for k, d in dispatchers().items()}
    docs = [scenarios.get("paper")]
    families = generators.FAMILIES
    for i, (name, entry) in enumerate(sorted(registry.planners().items())):
        if entry.cls is None:
            continue
        for knowledge in ("sensors", "map"):
            for aim in ("target", "intercept"):
                doc = generators.generate(families[(i + len(docs)) % len(families)], 1, 7 + i)[0]
                doc["max_iterations"] = 25
                doc["planner"] = {"algorithm": name, "knowledge": knowledge, "aim": aim}
                docs.append(doc)
    for doc in docs:
        run(doc)
    grown = {k: [str(s) for s in d.signatures[warmed.get(k, 0):]] for k, d in dispatchers().items()
             if len(d.signatures) > warmed.get(k, 0)}
    print(json.dumps({"runs": len(docs), "grown": grown}))
""")


def test_no_chase_compiles_a_kernel_after_warm_up() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, cwd=REPO, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["runs"] > 30  # the paper chase and every built-in planner, both knowledges and aims
    assert report["grown"] == {}, report["grown"]
