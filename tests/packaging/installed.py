"""What the installed-package tests share: the user's environment and a free port."""

from __future__ import annotations

import os
import socket
from pathlib import Path


def user_env(tmp: Path) -> dict[str, str]:
    """The environment of a user in ``tmp``: no PYTHONPATH into this tree."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV", "PATHCHASE_"))}
    env["HOME"] = str(tmp)
    env["NUMBA_CACHE_DIR"] = str(tmp / "numba-cache")
    return env


def free_port() -> int:
    """A TCP port nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
