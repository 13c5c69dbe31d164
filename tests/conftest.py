"""Suite-wide ordering: the long serial groups start first.

``make test`` runs under pytest-xdist with ``--dist loadgroup``: the tests of one
``xdist_group`` run one after another on one worker (they share a built wheel and its venv, or
one built docs site). Collected in file order, those groups came last and ran alone at the end
while the other worker sat idle; started first, they overlap the rest of the suite.
"""

from __future__ import annotations

import pytest

# the groups that run serially for minutes (tests/packaging's installed wheel, tests/docs' site)
FIRST = ("wheel", "docs-site")


def _rank(item: pytest.Item) -> int:
    mark = item.get_closest_marker("xdist_group")
    name = (mark.args[0] if mark.args else mark.kwargs.get("name")) if mark else None
    return FIRST.index(name) if name in FIRST else len(FIRST)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A stable sort: the FIRST groups in their order, everything else as collected."""
    items.sort(key=_rank)
