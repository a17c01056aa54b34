"""Code generation: a discrete tree → Python, C, BehaviorTree.CPP or Graphviz source.

The backends read only the tree IR (runtime/tree.py) and the expression IR
(runtime/expr.py); :mod:`._ops` lowers both into straight-line ops and a control
skeleton that every code generator shares.  docs/export.md describes each target's API.
"""

from __future__ import annotations

from .._source import CompileError
from ._ops import lower_tree

TARGETS = ("python", "c", "btcpp", "dot")


def export(program, tree, target: str, name: str | None = None) -> dict:
    """The generated files, ``{file name: text}``, for ``tree`` of ``program`` (its task
    gives the observation and action spaces).  ``name`` (default: the tree's name) names
    the files and the generated identifiers."""
    import importlib

    name = name or tree.name
    if target not in TARGETS:
        raise CompileError(None, f"unknown export target '{target}'; the targets are " + ", ".join(TARGETS))
    backend = importlib.import_module(f"{__name__}.{target}")
    try:
        if target in ("dot", "btcpp"):  # these print every node, reachable or not
            return backend.generate(program.task, tree, name)
        return backend.generate(lower_tree(program.task, tree, name))
    except ValueError as e:  # a non-finite parameter cannot be printed
        raise CompileError(None, f"cannot export tree '{tree.name}': {e}") from None


__all__ = ["TARGETS", "export"]
