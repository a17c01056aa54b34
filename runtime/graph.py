"""The derivation graph IR (paper §3.1, appendix D.1): every behavior tree a grammar
derives within a depth bound, with node sharing.

There is one :class:`Position` per (nonterminal, place in the derivation).  A position
holds the productions that may expand it; the choice between them is what the
architecture weights ω relax.  All productions at a position share its children: the
k-th occurrence of nonterminal N (at the same level) in any of them is the same child
position.  That keeps the graph's size O(n^d) rather than O((m·n)^d).

A production's body is a pattern: a :class:`GRef` to a child position, a :class:`GSite`
(a node call with its own parameters θ), or a :class:`GControl` (``seq`` / ``fallback``
over further patterns).  Positions are listed parents before children, so evaluating
them in reverse order is bottom-up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .nodes import NodeInstance


@dataclass(eq=False)
class GSite:
    """A node call in the graph: node instance, argument expressions, initial values."""

    index: int
    node: NodeInstance
    args: dict
    init: dict = field(default_factory=dict)  # param name -> value fixed by the grammar

    def initial_params(self, rng: np.random.Generator) -> dict:
        return {
            p.name: np.asarray(self.init[p.name], dtype=np.float64).copy() if p.name in self.init else p.initial(rng)
            for p in self.node.params
        }


@dataclass(eq=False)
class GRef:
    position: int


@dataclass(eq=False)
class GControl:
    kind: str  # "seq" | "fallback"
    children: list


@dataclass(eq=False)
class Production:
    label: str  # the production as written, e.g. "seq(Cond, BT)"
    body: object  # GRef | GSite | GControl


@dataclass(eq=False)
class Position:
    index: int
    nonterminal: str
    level: int
    parent: int | None
    productions: list

    @property
    def n_choices(self) -> int:
        return len(self.productions)


@dataclass(eq=False)
class DerivationGraph:
    depth: int
    positions: list
    sites: list

    @property
    def root(self) -> Position:
        return self.positions[0]

    def n_arch_params(self) -> int:
        """ω: one weight per production at every position that has a choice."""
        return sum(p.n_choices for p in self.positions if p.n_choices > 1)

    def n_node_params(self) -> int:
        """θ: the parameters of every node call in the graph."""
        return sum(s.node.n_params() for s in self.sites)

    def n_params(self) -> int:
        return self.n_arch_params() + self.n_node_params()
