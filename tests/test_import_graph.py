"""The module graph, function-level imports included: no cycle, and matplotlib only in plotting/.

``tests/test_layers.py`` checks that each import goes downwards between layers; inside a
layer (analysis imports analysis) a cycle can still form, and an import inside a function
hides it from Python's import machinery but not from a reader.  Here every ``import`` and
``from ... import`` statement of every module -- at any depth of the AST -- is an edge, and
the graph must be acyclic.  The package ``ngf_spectral/__init__.py`` (lazy re-exports of the
public API) is the one exemption, as in the layer test.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

from source_tree import parsed

PACKAGE = Path(__file__).resolve().parents[1] / "ngf_spectral"


def _dotted(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_dotted(p): p for p in PACKAGE.rglob("*.py")}


def _edges(path: Path) -> tuple[set[str], set[str]]:
    """(package modules imported, top-level third-party names imported), at any depth."""
    here = _dotted(path).split(".")
    package = here if path.stem == "__init__" else here[:-1]
    inside, outside = set(), set()
    for node in ast.walk(parsed(path)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            if module.split(".")[0] != "ngf_spectral":
                outside.add(module.split(".")[0])
                continue
            for alias in node.names:  # "from pkg import module" names the module itself
                target = f"{module}.{alias.name}"
                inside.add(target if target in MODULES else module)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                (inside if alias.name.split(".")[0] == "ngf_spectral" else outside).add(
                    alias.name if alias.name.startswith("ngf_spectral") else alias.name.split(".")[0])
    return {m for m in inside if m in MODULES and m != _dotted(path)}, outside


@cache
def _graph() -> dict[str, set[str]]:
    """The package's import graph (built when a test asks: parsing every module at import cost each
    pytest-xdist worker ~1 s of collection)."""
    return {m: _edges(p)[0] - {"ngf_spectral"} for m, p in MODULES.items() if m != "ngf_spectral"}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (a list of modules, first repeated last), or None."""
    colour: dict[str, int] = {}
    stack: list[str] = []

    def visit(v: str) -> list[str] | None:
        colour[v] = 1
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if colour.get(w) == 1:
                return stack[stack.index(w):] + [w]
            if w not in colour and (found := visit(w)):
                return found
        stack.pop()
        colour[v] = 2
        return None

    for v in sorted(graph):
        if v not in colour and (found := visit(v)):
            return found
    return None


def test_the_checker_finds_a_cycle() -> None:
    """The cycle finder itself, on a graph with a hidden three-module cycle and on a DAG."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_function_level_imports_are_edges() -> None:
    """An import inside a function counts (analysis/incline.py once imported hysteresis there)."""
    src = "def f():\n    from ngf_spectral.analysis.hysteresis import hstop_fold\n"
    tree = ast.parse(src)
    found = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert found == ["ngf_spectral.analysis.hysteresis"]


def test_module_graph_is_acyclic() -> None:
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle (function-level imports included): " + " -> ".join(cycle or [])


def test_matplotlib_only_in_plotting_and_above() -> None:
    """Nothing below plotting/ imports matplotlib (the CLI, above it, may: reproduce sets the backend)."""
    low = [m for m, p in MODULES.items()
           if "matplotlib" in _edges(p)[1] and m.split(".")[1:2] not in (["plotting"], ["cli"])]
    assert low == [], f"matplotlib imported below plotting/: {low}"
