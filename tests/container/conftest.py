"""The container images, built once per session with rootless podman (scripts/container-build.sh,
as scripts/rootless-podman.sh's user). What the tests measure (build times, image size, first-job
latency) is printed at the end of the run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest
from podman_helpers import IMAGE, MEASURED, REDIS_IMAGE, REPO, ROOTLESS, podman, unavailable


@pytest.fixture(scope="session")
def images() -> Iterator[tuple[str, str]]:
    """(the pathchase image, the Redis image), built from this work tree."""
    if shutil.which("podman") is None:
        unavailable("podman is not installed (scripts/system-deps.sh installs it)")
    info = subprocess.run(["bash", str(ROOTLESS), "podman", "info", "--format", "{{.Host.OCIRuntime.Name}}"],
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    if info.returncode != 0:
        unavailable(f"rootless podman does not work here: {info.stderr.strip()[-800:]}")
    start = time.monotonic()
    r = subprocess.run(["bash", str(REPO / "scripts" / "container-build.sh"), IMAGE, REDIS_IMAGE], capture_output=True,
                       text=True, timeout=3600, stdin=subprocess.DEVNULL, env=dict(os.environ, PYTHON=sys.executable))
    lines = r.stderr.splitlines()
    if r.returncode == 3:  # scripts/container-base.sh: no base image to be had
        unavailable("no base image: " + " ".join(line for line in lines if line.startswith("container-base:")))
    assert r.returncode == 0, "the build failed:\n" + "\n".join(lines[-60:])
    for line in lines:
        if line.startswith(("build: ", "container-base: debootstrap")):
            MEASURED[line.split(":", 1)[0] + ": " + line.split(" ", 2)[1]] = line.split(" ", 2)[2]
    MEASURED["images built in"] = f"{time.monotonic() - start:.0f} s (base included)"
    size = int(podman("image", "inspect", "--format", "{{.Size}}", IMAGE).stdout)
    base = podman("image", "inspect", "--format", '{{index .Config.Labels "pathchase.base"}}', IMAGE, check=False).stdout.strip()
    MEASURED["image size"] = f"{size / 1e6:.0f} MB" + (f" (on {base})" if base else "")
    yield IMAGE, REDIS_IMAGE


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if MEASURED:
        terminalreporter.section("container: measured")
        for what, value in MEASURED.items():
            terminalreporter.write_line(f"{what}: {value}")
