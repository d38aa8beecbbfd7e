"""The package's source files parsed once per test session (tests/test_layers.py and
tests/test_import_graph.py walk the same ~100 syntax trees, each test several times)."""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path


@cache
def parsed(path: Path) -> ast.Module:
    """The syntax tree of ``path`` (read-only use: the trees are shared between tests)."""
    return ast.parse(path.read_text(), str(path))
