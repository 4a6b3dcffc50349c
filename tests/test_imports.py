"""The package's modules import one another without cycles (function-level imports included)."""

from __future__ import annotations

import ast
from pathlib import Path

import rtmr

ROOT = Path(rtmr.__file__).parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """module -> the rtmr modules it imports anywhere in its source (``from a import b`` counts as
    ``a.b`` when ``a.b`` is a module, else ``a``)."""
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    targets.add(full if full in modules else base)
        # A package's __init__ is imported on the way to any of its modules; that edge is not a cycle.
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_inside_rtmr():
    graph = import_graph()
    assert "rtmr.train.loop" in graph and "rtmr.train.ppo" in graph["rtmr.train.loop"]
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_no_cycle_between_subpackages():
    graph = import_graph()
    package = lambda m: ".".join(m.split(".")[:2])  # noqa: E731
    packages: dict[str, set[str]] = {}
    for module, targets in graph.items():
        packages.setdefault(package(module), set())
        packages[package(module)] |= {package(t) for t in targets if package(t) != package(module)}
    for p in list(packages):
        for t in packages[p]:
            packages.setdefault(t, set())
    cycle = find_cycle(packages)
    assert cycle is None, " -> ".join(cycle)
