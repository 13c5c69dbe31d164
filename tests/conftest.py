"""Suite-wide ordering: the long serial groups start first, then the long tests, the short ones last.

``make test`` runs under pytest-xdist with ``--dist loadgroup``: the tests of one
``xdist_group`` run one after another on one worker (they share a built wheel and its venv, one
built docs site, or one live server and browser), every other test is a unit of its own, and a
worker is handed the next unit, in this order, when it has at most two tests left. Collected in
file order, the groups and the long service tests came last: one worker ran them alone at the
end while the other sat idle. So the order is "longest first": the groups (the wheel's, minutes,
first of all), then the files whose tests take tens of seconds each (live servers, documentation
pages, renders), then the rest, many short tests that even out the two workers at the end.

xdist's own reordering (``--loadscope-reorder``, on by default: the groups with the most tests
first) is turned off, so that this order is the one the workers follow.
"""

from __future__ import annotations

import pytest

# The groups, in the order they are handed out: tests/packaging's installed wheel (its venv, the
# plugins, the cold numba compile there: minutes), tests/docs' built site, the viewer in Chromium
# (one live server, one browser), and the modules that share one live server.
FIRST = ("wheel", "docs-site", "browser", "api-live", "cli-remote", "client-contract")
# Then the files of long tests (each tens of seconds: live servers, chases run by the docs' code
# blocks, renders), the longest single tests first; everything else after them, as collected.
SLOW = ("tests/service/test_overload.py", "tests/service/test_schemathesis.py", "tests/docs/test_code_blocks.py",
        "tests/service/", "tests/clients/test_render.py", "tests/core/test_observation.py")


def _rank(item: pytest.Item) -> int:
    mark = item.get_closest_marker("xdist_group")
    name = (mark.args[0] if mark.args else mark.kwargs.get("name")) if mark else None
    if name in FIRST:
        return FIRST.index(name)
    path = item.nodeid.split("::", 1)[0]
    slow = [i for i, prefix in enumerate(SLOW) if path.startswith(prefix)]
    return len(FIRST) + (slow[0] if slow else len(SLOW))


def pytest_configure(config: pytest.Config) -> None:
    if hasattr(config.option, "loadscopereorder"):  # pytest-xdist is there (the test extra)
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A stable sort: the FIRST groups in their order, the SLOW files in theirs, everything else as collected."""
    items.sort(key=_rank)
