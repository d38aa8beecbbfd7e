"""Small helpers the derivation notebooks share (``derivations/0*.py``).

Printing an expression under a label and asserting a named derivation check
were written out in every notebook; they live here once.
"""

from __future__ import annotations

import sympy as sp

from ngf_spectral.symbolic.equations import run_check

__all__ = ["show", "check"]


def show(label: str, expr: sp.Basic) -> None:
    """Print ``label:`` and the expression pretty-printed (unicode, no line wrapping)."""
    print(f"{label}:")
    print(sp.pretty(expr, use_unicode=True, wrap_line=False))
    print()


def check(name: str) -> None:
    """Run the derivation check ``name`` of :data:`ngf_spectral.symbolic.equations.CHECKS`,
    print ``[ok]`` or ``[FAILED]`` and fail the notebook on a failure."""
    ok = run_check(name)
    print(f"  [{'ok' if ok else 'FAILED'}] {name}")
    assert ok, name
