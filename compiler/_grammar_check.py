"""The grammar block checked into a Grammar whose start symbol derives a tree within depth."""

from __future__ import annotations

from dataclasses import dataclass, field

from btc.runtime.nodes import NodeInstance
from btc.runtime.task import Task
from btc.runtime.train.config import SynthConfig

from . import ast
from ._call_check import CONTROL_NAMES, call_site
from ._exprs import suggest
from ._source import CompileError, Span


@dataclass(eq=False)
class PControl:
    kind: str  # "seq" | "fallback"
    children: list
    span: Span = field(repr=False)


@dataclass(eq=False)
class PSymbol:
    name: str
    span: Span = field(repr=False)


@dataclass(eq=False)
class PCall:
    node: NodeInstance
    args: dict  # name -> Expr over inputs
    init: dict  # param name -> np.ndarray, values the grammar fixes as initial values
    span: Span = field(repr=False)


@dataclass(eq=False)
class Grammar:
    start: str
    rules: dict  # nonterminal -> [production]
    spans: dict  # nonterminal -> Span of its rule's name


def check_grammar(block: ast.GrammarBlock, task: Task, synth: SynthConfig, synth_block, templates: dict) -> Grammar:
    if not block.rules:
        raise CompileError(block.span, "empty grammar: write at least one rule, e.g. BT := constant()")
    spans: dict = {}
    for rule in block.rules:
        name = rule.name
        if not name.id[0].isupper():
            raise CompileError(name.span, f"nonterminal names start with a capital letter: '{name.id.capitalize()}'")
        if name.id in spans:
            raise CompileError(name.span, f"duplicate definition of nonterminal '{name.id}'")
        spans[name.id] = name.span
    rules = {}
    for rule in block.rules:
        rules[rule.name.id] = [_production(p, task, spans, templates) for p in rule.productions]
    start = block.rules[0].name.id
    grammar = Grammar(start, rules, spans)
    _check_unit_cycles(grammar)
    _check_termination(grammar, synth.depth, synth_block)
    return grammar


def _check_unit_cycles(grammar: Grammar) -> None:
    """A bare nonterminal adds no depth, so a cycle of them (``BT := BT | Act``, or
    ``BT := Sub | Act`` with ``Sub := BT``) would unfold into positions without end; it
    also adds no tree that the cycle's other productions do not give.  Refused at the
    production that closes the cycle."""
    units = {name: [p for p in prods if isinstance(p, PSymbol)] for name, prods in grammar.rules.items()}
    done: set = set()

    def visit(name: str, path: list) -> None:
        if name in done:
            return
        for p in units[name]:
            if p.name in path:
                cycle = " → ".join(path[path.index(p.name) :] + [p.name])
                raise CompileError(
                    p.span,
                    f"'{p.name}' derives itself through bare nonterminals ({cycle}), which add no depth, "
                    "so the derivation graph would never end: remove one production of the cycle",
                )
            visit(p.name, path + [p.name])
        done.add(name)

    for name in grammar.rules:
        visit(name, [name])


def _production(node, task: Task, spans: dict, templates: dict):
    if isinstance(node, (ast.Symbol, ast.Name)):
        name = node.name if isinstance(node, ast.Symbol) else node.id
        if name not in spans:
            if name in templates:
                raise CompileError(node.span, f"'{name}' is a node: call it, e.g. '{name}(…)'")
            raise CompileError(node.span, f"unknown nonterminal '{name}'" + suggest(name, spans))
        return PSymbol(name, node.span)
    if isinstance(node, ast.Call):
        if node.func.id in CONTROL_NAMES:
            if node.keywords:
                raise CompileError(node.keywords[0].span, f"'{node.func.id}' takes no keyword arguments")
            if not node.args:
                raise CompileError(node.span, f"'{node.func.id}' needs at least one child")
            children = [_production(c, task, spans, templates) for c in node.args]
            return PControl(node.func.id, children, node.span)
        n, args, params = call_site(node, task, templates)
        return PCall(n, args, params, node.span)
    raise CompileError(node.span, "expected a nonterminal, a node call, or seq(…) / fallback(…)")


def _check_termination(grammar: Grammar, depth: int, synth_block) -> None:
    h = min_heights(grammar)
    for name, height in h.items():
        if height is None:
            raise CompileError(grammar.spans[name], f"'{name}' can never derive a complete tree: every production refers back to it")
    check_depth(grammar, depth, "raise depth in the synth block")


def check_depth(grammar: Grammar, depth: int, hint: str) -> None:
    """The start symbol must derive a complete tree within ``depth``; ``hint`` says where
    the depth came from and how to raise it."""
    need = min_heights(grammar)[grammar.start]
    if need is not None and need > depth:
        raise CompileError(
            grammar.spans[grammar.start],
            f"start symbol '{grammar.start}' cannot derive a complete tree within depth {depth} "
            f"(the smallest tree needs depth {need}); {hint}",
        )


def min_heights(grammar: Grammar) -> dict:
    """The least depth at which each nonterminal derives a complete tree (None: never).

    Depth counts levels of nodes: a leaf is 1, a control node is one more than its
    deepest child, and a bare nonterminal (``BT := Act``) adds nothing.
    """
    h: dict = {name: None for name in grammar.rules}

    def height(p):
        if isinstance(p, PCall):
            return 1
        if isinstance(p, PSymbol):
            return h[p.name]
        hs = [height(c) for c in p.children]
        return None if any(x is None for x in hs) else 1 + max(hs)

    changed = True
    while changed:
        changed = False
        for name, prods in grammar.rules.items():
            options = [x for x in (height(p) for p in prods) if x is not None]
            best = min(options) if options else None
            if best is not None and (h[name] is None or best < h[name]):
                h[name] = best
                changed = True
    return h
