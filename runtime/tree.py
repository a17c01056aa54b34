"""The discrete behavior tree IR: what synthesis produces, what users write by hand, what
the tick interpreter runs and what every backend prints."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .expr import Expr
from .nodes import NodeInstance


class Status(enum.Enum):
    SUCCESS = "success"
    FAILURE = "failure"
    RUNNING = "running"


@dataclass(eq=False)
class Sequence:
    children: list


@dataclass(eq=False)
class Fallback:
    children: list


@dataclass(eq=False)
class Leaf:
    """A condition or action node with its call arguments (expressions over the task's
    inputs) and bound parameter values."""

    node: NodeInstance
    args: dict  # name -> Expr over task inputs, in the node's argument order
    params: dict = field(default_factory=dict)  # name -> np.ndarray
    where: object = field(default=None, repr=False)  # the call's place in a tree block (a compiler Span), for reports

    @property
    def kind(self) -> str:
        return self.node.kind


@dataclass(eq=False)
class Tree:
    name: str
    root: object  # Sequence | Fallback | Leaf

    @property
    def n_nodes(self) -> int:
        """How many nodes the tree has: control nodes and leaves."""
        return count_nodes(self.root)

    @property
    def n_params(self) -> int:
        """How many parameter values its leaves hold, in all (array elements counted)."""
        return count_params(self.root)


CONTROL = (Sequence, Fallback)


def control_name(node) -> str:
    return "seq" if isinstance(node, Sequence) else "fallback"


def leaves(node) -> list:
    """Leaves in tick order (depth first, left to right)."""
    if isinstance(node, CONTROL):
        return [leaf for child in node.children for leaf in leaves(child)]
    return [node]


def count_nodes(node) -> int:
    if isinstance(node, CONTROL):
        return 1 + sum(count_nodes(c) for c in node.children)
    return 1


def count_params(node) -> int:
    return sum(int(np.size(v)) for leaf in leaves(node) for v in leaf.params.values())


def depth(node) -> int:
    if isinstance(node, CONTROL):
        return 1 + max(depth(c) for c in node.children)
    return 1


def structure(node):
    """A hashable description of a tree, parameters included bit for bit, for
    comparing trees (the print ↔ parse round trip)."""
    if isinstance(node, CONTROL):
        return (control_name(node), tuple(structure(c) for c in node.children))
    return (
        node.kind,
        node.node.name,
        tuple((k, _expr_key(v)) for k, v in node.args.items()),
        tuple((k, np.asarray(v, dtype=np.float64).tobytes(), np.shape(v)) for k, v in sorted(node.params.items())),
    )


def _expr_key(e: Expr):
    from .expr import children

    fields = tuple((k, v.tobytes() if isinstance(v, np.ndarray) else v) for k, v in vars(e).items() if not isinstance(v, (Expr, tuple)))
    return (type(e).__name__, fields, tuple(_expr_key(c) for c in children(e)))
