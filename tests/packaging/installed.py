"""What the installed-package tests share: the user's environment, a free port, a running serve."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx


def user_env(tmp: Path, venv: Path) -> dict[str, str]:
    """The environment of a user of ``venv`` in ``tmp``: no PYTHONPATH into this tree. The
    compiled-kernel cache belongs to the install, as a user's would (numba keys it on the
    installed files): the first command compiles the kernels (~20 s of CPU), later ones reuse them."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV", "PATHCHASE_"))}
    env["HOME"] = str(tmp)
    env["NUMBA_CACHE_DIR"] = str(venv.parent / "numba-cache")
    return env


def free_port() -> int:
    """A TCP port nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def serving(venv: Path, tmp: Path, *, workers: int, ready_within: float) -> Iterator[str]:
    """``pathchase serve`` of ``venv`` (embedded queue, ``workers`` workers) run as a user in
    ``tmp`` would; yields its URL once ``/readyz`` answers 200, and stops it (its whole process
    group) afterwards."""
    port = free_port()
    log = tmp / "serve.log"
    with open(log, "wb") as fh:
        proc = subprocess.Popen([str(venv / "bin" / "pathchase"), "serve", "--port", str(port), "--workers",
                                 str(workers), "--data-dir", str(tmp / "data")], stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, cwd=tmp, env=user_env(tmp, venv), start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + ready_within
        # one client for the whole wait (each httpx.get() builds a client and its TLS context)
        with httpx.Client(timeout=1) as probe:
            while True:
                assert proc.poll() is None, f"serve exited with {proc.returncode}: {log.read_text(errors='replace')[-3000:]}"
                try:
                    if probe.get(url + "/readyz").status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, f"serve did not become ready: {log.read_text(errors='replace')[-3000:]}"
                time.sleep(0.2)
        yield url
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
