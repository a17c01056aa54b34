"""Lowering: a checked grammar → the derivation graph up to the depth bound, with node
sharing, and with the productions that cannot finish in the remaining depth pruned."""

from __future__ import annotations

from btc.runtime.graph import DerivationGraph, GControl, GRef, GSite, Position, Production

from ._grammar_check import Grammar, PCall, PSymbol, min_heights, tree_height
from ._print import call_string


def lower(grammar: Grammar, depth: int) -> DerivationGraph:
    heights = min_heights(grammar)
    positions: list = []
    sites: list = []
    queue = []

    def new_position(nonterminal: str, level: int, parent) -> int:
        pos = Position(len(positions), nonterminal, level, parent, [])
        positions.append(pos)
        queue.append(pos)
        return pos.index

    def height(p) -> int:
        return tree_height(p, heights)

    new_position(grammar.start, 1, None)
    while queue:
        pos = queue.pop(0)
        children: dict = {}  # (nonterminal, occurrence, level) -> position index: node sharing

        def build(p, level: int, counts: dict):
            if isinstance(p, PCall):
                site = GSite(len(sites), p.node, p.args, p.init)
                sites.append(site)
                return site
            if isinstance(p, PSymbol):
                k = counts.get((p.name, level), 0)
                counts[(p.name, level)] = k + 1
                key = (p.name, k, level)
                if key not in children:
                    children[key] = new_position(p.name, level, pos.index)
                return GRef(children[key])
            return GControl(p.kind, [build(c, level + 1, counts) for c in p.children])

        for prod in grammar.rules[pos.nonterminal]:
            if pos.level + height(prod) - 1 > depth:
                continue  # cannot finish within the depth bound
            pos.productions.append(Production(label(prod), build(prod, pos.level, {})))
    return DerivationGraph(depth, positions, sites)


def label(p) -> str:
    if isinstance(p, PSymbol):
        return p.name
    if isinstance(p, PCall):
        return call_string(p.node.name, p.args, p.init)
    return p.kind + "(" + ", ".join(label(c) for c in p.children) + ")"
