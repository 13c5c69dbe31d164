"""Data files shipped inside the package: the Moving AI and BARN benchmark subsets that
``pathchase bench --suite movingai`` / ``--suite barn`` read (their ``SOURCE.md`` files give the
origin, licence and attribution of every file)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def benchmarks_dir() -> Path:
    """The folder holding ``movingai/`` and ``barn/`` as installed with the package.

    Raises
    ------
    FileNotFoundError
        When the package is not installed as plain files (e.g. imported from a zip archive),
        so the folder has no path on disk.
    """
    root = files(__name__) / "benchmarks"
    if not isinstance(root, Path) or not root.is_dir():
        raise FileNotFoundError(f"the packaged benchmark data is not a folder on disk: {root}")
    return root
