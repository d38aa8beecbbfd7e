"""The architecture, checked: layers import only downwards, and no module uses
another module's private names.

The layers, lowest first (README "Layout"): the foundation (errors, input
validation, the version), ``model``, ``spectral``, ``solvers``, ``analysis``
and ``symbolic``, ``io``, ``plotting``, ``cli``.  A module may import from
its own layer or a lower one; the package's ``__init__`` re-exports the
public API and is exempt.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from source_tree import parsed

PACKAGE = Path(__file__).resolve().parents[1] / "ngf_spectral"

RANK = {
    "_version": 0,
    "errors": 0,
    "validation": 0,
    "results": 0,
    "blas": 0,
    "model": 1,
    "spectral": 2,
    "solvers": 3,
    "analysis": 4,
    "symbolic": 4,
    "io": 5,
    "plotting": 6,
    "cli": 7,
}


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE or p.stem not in ("__init__", "__main__"))


def _dotted(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(dotted: str) -> str:
    parts = dotted.split(".")
    assert parts[0] == "ngf_spectral", dotted
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(module, imported names, line) for every ngf_spectral import, resolved to absolute form."""
    tree = parsed(path)
    here = _dotted(path).split(".")
    package = here if path.stem == "__init__" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            if module.split(".")[0] == "ngf_spectral":
                out.append((module, [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "ngf_spectral":
                    out.append((a.name, [], node.lineno))
    return out


def _all_modules_set() -> set[str]:
    return {_dotted(p) for p in PACKAGE.rglob("*.py")}


def test_every_module_is_in_a_layer() -> None:
    for path in _modules():
        assert _layer(_dotted(path)) in RANK, f"{path.relative_to(PACKAGE)} is in no layer"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_downwards(path: Path) -> None:
    mine = RANK[_layer(_dotted(path))]
    known = _all_modules_set()
    for module, names, line in _imports(path):
        targets = [module]
        if module == "ngf_spectral" or (module in known and any(f"{module}.{n}" in known for n in names)):
            targets = [f"{module}.{n}" for n in names if f"{module}.{n}" in known] or [module]
        for target in targets:
            layer = _layer(target)
            assert layer in RANK, f"{path.name}:{line} imports {target}, which is in no layer"
            assert RANK[layer] <= mine, (
                f"{path.relative_to(PACKAGE)}:{line} (layer {_layer(_dotted(path))}) imports {target} "
                f"from the higher layer {layer}"
            )


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_names_across_modules(path: Path) -> None:
    mine = _dotted(path)
    for module, names, line in _imports(path):
        for n in names:
            assert not (n.startswith("_") and n != "__version__"), (
                f"{path.relative_to(PACKAGE)}:{line} imports the private name {n} from {module}"
            )
        assert not any(part.startswith("_") and part != "_version" for part in module.split(".")), (
            f"{mine}:{line} imports the private module {module}"
        )
    # attribute access to a private name of an imported module alias (e.g. ``bvp._tail``)
    tree = parsed(path)
    aliases = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ngf_spectral"):
            aliases |= {a.asname or a.name for a in node.names}
        elif isinstance(node, ast.Import):
            aliases |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.startswith("ngf_spectral")}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            pytest.fail(f"{path.relative_to(PACKAGE)}:{node.lineno} uses the private {node.value.id}.{node.attr}")
