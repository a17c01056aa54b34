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
            fixed = name.id[0].upper() + name.id[1:]
            raise CompileError(name.span, f"nonterminal names start with a capital letter: '{name.id}' should be '{fixed}'")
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
    _check_graph_size(grammar, synth, synth_block)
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


def _check_graph_size(grammar: Grammar, synth: SynthConfig, synth_block) -> None:
    """The derivation graph at ``depth`` must fit the bounds, located at the synth
    block's ``depth`` (or at the start symbol, where the depth is the default)."""
    span = None
    if synth_block is not None:
        for item in synth_block.settings:
            if item.name.id == "depth":
                span = item.value.span
    check_graph_size(grammar, synth, span or grammar.spans[grammar.start], "" if span is not None else " (depth = N in the synth block)")


@dataclass(frozen=True)
class GraphSize:
    """What :func:`btc.compiler.lower` would build, counted without building it."""

    positions: int
    sites: int
    arch_params: int  # ω
    node_params: int  # θ

    @property
    def params(self) -> int:
        return self.arch_params + self.node_params


def graph_sizes(grammar: Grammar):
    """``(depth, GraphSize)`` for depth = 1, 2, …: the derivation graph's size at each
    depth bound, counted level by level without building it, as ``lower`` builds it
    (productions pruned by height, the k-th occurrence of a nonterminal at a level
    shared).  A position's subgraph depends only on its nonterminal and the depth left
    below it, so each (nonterminal, depth left) is counted once.  Ends where the sizes
    stop growing (a grammar without recursion)."""
    heights = min_heights(grammar)
    if any(h is None for h in heights.values()):
        return

    def height(p) -> int:
        return tree_height(p, heights)

    def offset(p) -> int:  # how many levels below its position a production reaches
        return max((1 + offset(c) for c in p.children), default=0) if isinstance(p, PControl) else 0

    span_levels = max(offset(p) for prods in grammar.rules.values() for p in prods)
    tallest = max(height(p) for prods in grammar.rules.values() for p in prods)
    table: list = [None]  # table[r][name]: size of a position of `name` with r levels left

    def count(name: str, r: int, row: dict) -> tuple:
        if name in row:
            return row[name]
        kept = [p for p in grammar.rules[name] if height(p) <= r]
        sites = theta = 0
        shared: dict = {}  # (nonterminal, level below) -> child positions: the most any production has

        def walk(p, j: int, counts: dict) -> None:
            nonlocal sites, theta
            if isinstance(p, PCall):
                sites += 1
                theta += p.node.n_params()
            elif isinstance(p, PSymbol):
                counts[(p.name, j)] = counts.get((p.name, j), 0) + 1
            else:
                for c in p.children:
                    walk(c, j + 1, counts)

        for p in kept:
            counts: dict = {}
            walk(p, 0, counts)
            for key, k in counts.items():
                shared[key] = max(shared.get(key, 0), k)
        positions, arch = 1, (len(kept) if len(kept) > 1 else 0)
        for (child, j), k in shared.items():
            c = count(child, r, row) if j == 0 else table[r - j][child]
            positions, sites, arch, theta = positions + k * c[0], sites + k * c[1], arch + k * c[2], theta + k * c[3]
        row[name] = (positions, sites, arch, theta)
        return row[name]

    r = 0
    while True:
        r += 1
        row: dict = {}
        for name in grammar.rules:
            count(name, r, row)
        table.append(row)
        yield r, GraphSize(*row[grammar.start])
        if r > tallest + span_levels and all(table[r - i] == row for i in range(1, span_levels + 2)):
            return  # no recursion: every deeper bound gives this graph


def graph_size(grammar: Grammar, depth: int) -> GraphSize:
    """The size of the derivation graph at ``depth``, without building it."""
    last = None
    for d, last in graph_sizes(grammar):  # noqa: B007  # the last one counted is the answer
        if d == depth:
            break
    assert last is not None
    return last


def _over(size: GraphSize, config: SynthConfig) -> list:
    """The bounds ``size`` passes, as ``(setting, what)``."""
    over = []
    if size.positions > config.max_positions:
        over.append(("max_positions", f"{size.positions:,} positions"))
    if size.params > config.max_parameters:
        over.append(("max_parameters", f"{size.params:,} parameters"))
    return over


def check_graph_size(grammar: Grammar, config: SynthConfig, span: Span | None, where: str) -> None:
    """Refuse a depth whose derivation graph has more positions than ``max_positions`` or
    more parameters than ``max_parameters``, naming its size and the largest depth that
    fits.  Counted level by level without building anything, so ``btc check`` refuses a
    depth of 40 at once.  ``where`` says how the depth was set (for the advice)."""
    need = min_heights(grammar)[grammar.start]
    fits = first_over = None
    exact = None  # the size at config.depth, when counted
    for d, size in graph_sizes(grammar):
        if first_over is None:
            if _over(size, config):
                first_over = (d, size)
            elif d >= config.depth:
                return
            else:
                fits = d
        if first_over is not None and (d >= config.depth or d > first_over[0] + 200):
            exact = size if d >= config.depth else None
            break
    else:  # the sizes stopped growing before config.depth: it is the last one
        if first_over is None:
            return
        exact = size
    assert first_over is not None
    over = _over(exact if exact is not None else first_over[1], config)
    if exact is not None:
        size_text = " and ".join(f"{text} (more than {name} = {getattr(config, name):,})" for name, text in over)
    else:  # too deep to count: the size where the bound was passed
        size_text = "more than " + " and ".join(text for _, text in over) + f" (already at depth {first_over[0]})"
    raise_ = " and ".join(name for name, _ in over)
    if fits is not None and need is not None and fits >= need:
        advice = f"the largest depth that fits is {fits}: lower depth{where}, or raise {raise_}"
    else:
        advice = (
            f"no depth fits, not even {need}, the least at which '{grammar.start}' derives a tree: simplify the grammar, or raise {raise_}"
        )
    raise CompileError(span, f"depth {config.depth} makes a derivation graph of {size_text}; {advice}")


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
    return least_fixed_point(grammar, tree_height)


def tree_height(p, h: dict):
    """The least height of a complete tree that production body ``p`` derives, given
    each nonterminal's least height ``h`` (None: none finishes)."""
    if isinstance(p, PCall):
        return 1
    if isinstance(p, PSymbol):
        return h[p.name]
    hs = [tree_height(c, h) for c in p.children]
    return None if any(x is None for x in hs) else 1 + max(hs)


def least_fixed_point(grammar: Grammar, measure) -> dict:
    """Each nonterminal's least ``measure(production, values)`` over its productions,
    iterated from "none" (None) until no value shrinks: the least depths at which the
    grammar's rules, recursive ones included, derive what ``measure`` asks for."""
    values: dict = {name: None for name in grammar.rules}
    changed = True
    while changed:
        changed = False
        for name, prods in grammar.rules.items():
            options = [x for x in (measure(p, values) for p in prods) if x is not None]
            best = min(options) if options else None
            if best is not None and (values[name] is None or best < values[name]):
                values[name] = best
                changed = True
    return values
