"""The project's import graph, read from the source (no module is imported), and its two rules.

1. Direction: the packages are layered ``planner_core`` < ``service`` < ``clients``; no module of
   a lower package imports a higher one, anywhere in the module (top level, inside a function,
   under ``if TYPE_CHECKING:``).
2. No circle: inside each package, no module reaches itself through imports (every import
   counts, lazy ones included: a circle hidden in a function is still a circle in the design).

``python scripts/import_graph.py [ROOT]`` prints every violation and exits 1 if there is one
(``make lint`` runs it); ``tests/packaging/test_import_graph.py`` calls :func:`check` on this
tree and on small trees made to fail.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

LAYERS: tuple[str, ...] = ("planner_core", "service", "clients")

# Circles allowed for now (issue 13), each the set of modules of one circle: one being untied on
# another branch, two found by this check. Empty it as they go: the check then enforces every edge.
KNOWN_CIRCLES: tuple[frozenset[str], ...] = (
    # none: every package is free of import circles (service.rq_failures, clients.colours
    # and service.deps untied the last ones)
)


def modules(root: Path, packages: Iterable[str] = LAYERS) -> dict[str, Path]:
    """Every module of ``packages`` under ``root``: dotted name -> file."""
    found: dict[str, Path] = {}
    for package in packages:
        base = root / package
        for path in sorted(base.rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def _imports(tree: ast.AST, name: str, is_package: bool) -> list[tuple[str, list[str]]]:
    """Every import statement in ``tree`` as ``(module, names)``: ``import a.b`` is
    ``("a.b", [])``, ``from a import b, c`` is ``("a", ["b", "c"])`` (relative ones resolved)."""
    out: list[tuple[str, list[str]]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((alias.name, []) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                here = name.split(".") if is_package else name.split(".")[:-1]
                up = here[: len(here) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            out.append((base, [alias.name for alias in node.names]))
    return out


def graph(root: Path, packages: Sequence[str] = LAYERS) -> dict[str, set[str]]:
    """module -> the project modules it imports. ``from a import b`` counts as an import of the
    module ``a.b`` if there is one, else of ``a`` (a name from ``a``); an import of ``a.b.c``
    counts as ``a.b.c`` only, not as its parent packages."""
    mods = modules(root, packages)
    edges: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        targets: set[str] = set()
        for base, names in _imports(tree, name, path.name == "__init__.py"):
            if not names:
                if base in mods:
                    targets.add(base)
                continue
            for imported in names:
                if f"{base}.{imported}" in mods:
                    targets.add(f"{base}.{imported}")
                elif base in mods:
                    targets.add(base)
        targets.discard(name)
        edges[name] = targets
    return edges


def direction_violations(edges: dict[str, set[str]], layers: Sequence[str] = LAYERS) -> list[str]:
    """``module -> target`` for every import of a higher layer's module."""
    rank = {package: i for i, package in enumerate(layers)}
    out = []
    for source in sorted(edges):
        for target in sorted(edges[source]):
            s, t = rank[source.split(".")[0]], rank[target.split(".")[0]]
            if t > s:
                out.append(f"{source} -> {target} (a {layers[s]} module imports {layers[t]})")
    return out


def circles(edges: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan), each a circle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(edges) + 100))
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sorted(found, key=sorted)


def check(root: Path, packages: Sequence[str] = LAYERS,
          known_circles: Iterable[frozenset[str]] = KNOWN_CIRCLES) -> list[str]:
    """Every violation of the two rules in the tree at ``root``, one line each ([] if none).

    A circle is allowed only if it is exactly one of ``known_circles``; a known circle that no
    longer exists is reported too, so the allow-list cannot outlive its reason."""
    edges = graph(root, packages)
    problems = direction_violations(edges, packages)
    known = set(known_circles)
    present = circles(edges)
    for circle in present:
        if circle not in known:
            problems.append("import circle: " + " <-> ".join(sorted(circle)))
    for circle in sorted(known - set(present), key=sorted):
        problems.append("known circle is gone, remove it from KNOWN_CIRCLES: " + ", ".join(sorted(circle)))
    return problems


def main(argv: Sequence[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1]
    problems = check(root)
    for line in problems:
        print(f"import-graph: {line}")
    if not problems:
        print(f"import-graph: ok ({' < '.join(LAYERS)}, no circle outside KNOWN_CIRCLES)")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
