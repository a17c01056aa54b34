"""Extraction: a trained derivation graph → one discrete behavior tree (paper §3.3,
Algorithm 1 and appendix B).

The trained weights come as plain data: ``omega`` maps a position's index to the logits
over its productions (positions with a single production need no entry), ``theta`` maps
a call site's index to its parameter values.

``fallback`` extraction (Algorithm 1) walks the positions breadth first from the root.
At each position it keeps every production whose probability softmax(ω) is within λ of
the most likely one (p ≥ p_max − λ, so λ = 0 keeps exact ties only); several kept
productions are wrapped in a Fallback with no condition, ordered by ascending probability
(the paper's order: the likeliest is the last resort) or descending, ties in the order
the grammar lists them — except that candidates that never fail (an action, a Sequence
of actions…) go behind those that can: a candidate that always succeeds ends every tick
that reaches it, so any candidate behind it could never run.  The kept productions' child positions join the queue.  Finally
a new Fallback root puts a catch-all action behind the tree.

With ``catch_all = 1`` (off by default: measured in docs/language.md) the catch-all is
the root's likeliest production that Algorithm 1 did not keep and that is one action — in
the paper's grammar ``BT := … | Act``, the search's own unconditioned action — extracted
greedily with its trained parameters
(:func:`search_catch_all_tree`).  The soft policy runs that alternative on every state,
weighted by its probability, so on the ticks in which the kept productions run no action
the search's policy acted where a default would not.  Otherwise, or where the root
has no such production, it is the standard library's ``constant()`` (the graph's
own instance when the grammar uses it) with ``a`` set to the task's default value
(:meth:`~btc.runtime.task.ActionSpace.default_value`): a tick that runs no action yields
the default action anyway, so that catch-all changes nothing in the hard semantics as
extracted and only gives fine-tuning a parameter for those ticks (the paper's "action
node to capture unexpected actions").  Either way the catch-all never changes a tick in
which the kept tree acts, and pruning (:mod:`btc.runtime.prune`) removes it where it
never runs.

``greedy`` extraction (the paper's ablation) keeps the most likely production everywhere
(the first on ties) and adds no catch-all.

A position shared by several kept productions is extracted once but appears, as a copy
with its own parameter arrays, under each of them: the result is a tree, and fine-tuning
may move the copies apart.  The result is simplified by :func:`btc.runtime.simplify.simplify`,
which provably leaves the hard semantics unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ..graph import DerivationGraph, GControl, GRef, GSite
from ..simplify import simplify
from ..tree import Fallback, Leaf, Sequence
from .config import Extract


@dataclass(frozen=True)
class Choice:
    """What extraction kept at one position: production indices in tree order, and the
    probabilities of all the position's productions."""

    position: int
    kept: tuple
    probs: tuple


def probabilities(graph: DerivationGraph, omega: dict, index: int) -> np.ndarray:
    n = graph.positions[index].n_choices
    if n == 1 and index not in omega:
        return np.ones(1)
    logits = np.asarray(omega[index], dtype=np.float64).reshape(-1)
    if logits.shape != (n,):
        raise ValueError(f"position {index} has {n} productions but ω gives {logits.size} logits")
    e = np.exp(logits - logits.max())
    return e / e.sum()


def identify(probs: np.ndarray, method: Extract) -> tuple:
    """The IDENTIFY function of Algorithm 1: the productions kept at a position, in the
    order they go under the position's Fallback."""
    if method.method == "greedy":
        return (int(np.argmax(probs)),)
    top = probs.max()
    kept = [i for i, p in enumerate(probs) if p >= top - method.threshold]
    sign = 1.0 if method.order == "ascending" else -1.0
    return tuple(sorted(kept, key=lambda i: (sign * probs[i], i)))


def choices(graph: DerivationGraph, omega: dict, method: Extract = Extract()) -> dict:
    """Breadth first from the root: {position index: Choice} for every position reached."""
    out: dict = {}
    queue = [0]
    while queue:
        index = queue.pop(0)
        if index in out:
            continue
        probs = probabilities(graph, omega, index)
        kept = identify(probs, method)
        out[index] = Choice(index, kept, tuple(float(p) for p in probs))
        for k in kept:
            queue.extend(refs(graph.positions[index].productions[k].body))
    return out


def refs(pattern) -> list:
    """The child positions a production refers to, left to right."""
    if isinstance(pattern, GRef):
        return [pattern.position]
    if isinstance(pattern, GControl):
        return [r for c in pattern.children for r in refs(c)]
    return []


def extract(graph: DerivationGraph, omega: dict, theta: dict, task, method: Extract = Extract(), search_catch_all: bool = False):
    """The extracted tree's root, by the ``extract`` synth setting; ``search_catch_all``
    takes the catch-all from the search (:func:`search_catch_all_tree`) where it has one."""
    chosen = choices(graph, omega, method)
    root = build(graph, theta, lambda index: chosen[index].kept, GRef(0))
    if method.method != "greedy":
        # behind a tree that never fails no catch-all runs: the default one stays, for pruning to drop
        searched = search_catch_all_tree(graph, omega, theta, chosen[0].kept) if search_catch_all and not never_fails(root) else None
        root = Fallback([root, searched or catch_all(graph, task)])
    return simplify(root)


def build(graph: DerivationGraph, theta: dict, kept, body):
    """The tree a production body stands for, ``kept(index)`` giving the productions taken
    at each position it reaches (several go under a Fallback, those that never fail last)."""
    if isinstance(body, GRef):
        prods = graph.positions[body.position].productions
        trees = [build(graph, theta, kept, prods[k].body) for k in kept(body.position)]
        trees.sort(key=never_fails)  # stable: the order chosen, within each group
        return trees[0] if len(trees) == 1 else Fallback(trees)
    if isinstance(body, GSite):
        return Leaf(body.node, dict(body.args), site_params(body, theta))
    children = [build(graph, theta, kept, c) for c in body.children]
    return Sequence(children) if body.kind == "seq" else Fallback(children)


def greedy_choice(graph: DerivationGraph, omega: dict) -> Callable[[int], tuple]:
    """``kept`` for :func:`build`: the likeliest production at every position."""
    return lambda index: identify(probabilities(graph, omega, index), Extract("greedy"))


def greedy_with_condition(graph: DerivationGraph, omega: dict, theta: dict) -> tuple | None:
    """(root production index, tree): greedy extraction's tree under the root's likeliest
    production whose tree, greedy below it, reaches a condition — greedy extraction's own
    tree where that one does; None where no root production's does."""
    probs = probabilities(graph, omega, 0)
    greedy = greedy_choice(graph, omega)
    for k in sorted(range(len(probs)), key=lambda i: (-probs[i], i)):
        tree = simplify(build(graph, theta, greedy, graph.positions[0].productions[k].body))
        if has_condition(tree):
            return k, tree
    return None


def has_condition(node) -> bool:
    """Whether a tick can reach a condition."""
    return reaches(node, lambda leaf: leaf.kind == "condition")


def reads_input(node) -> bool:
    """Whether a tick can reach a node that reads the task's inputs (through call
    arguments or history features): a tree whose ticks reach none is an open-loop policy."""
    return reaches(node, lambda leaf: bool(leaf.args or leaf.node.histories))


def reaches(node, wanted: Callable[[Leaf], bool]) -> bool:
    """Whether a tick can reach a ``wanted`` leaf."""
    return any(wanted(leaf) for leaf in reachable(node))


def reachable(node) -> Iterator[Leaf]:
    """The leaves a tick can reach: those left of every Fallback child that never fails."""
    if isinstance(node, (Sequence, Fallback)):
        for child in node.children:
            yield from reachable(child)
            if isinstance(node, Fallback) and never_fails(child):
                return
    else:
        yield node


def acts_one_way(node, task) -> bool:
    """Discrete actions: whether every tick takes the same action whatever the inputs —
    each action a tick can reach is a constant with the same argmax, and so is the
    default where a tick can run none.  Such a tree is an open-loop policy, however its
    conditions route the ticks."""
    if not task.action.discrete:
        return False
    taken = set()
    for leaf in reachable(node):
        if leaf.kind != "action":
            continue
        if leaf.args or leaf.node.histories:
            return False
        taken.add(int(np.argmax(leaf.node.evaluate({}, leaf.params, {}))))
    if {"S0", "F0"} & outcomes(node):
        taken.add(int(np.argmax(task.action.default_value())))
    return len(taken) <= 1


def outcomes(node) -> set:
    """The outcomes a tick of ``node`` can have, each condition free to hold or not: "SA",
    "S0", "FA", "F0" — success or failure, an action run or none (the soft semantics'
    channels)."""
    if not isinstance(node, (Sequence, Fallback)):
        return {"SA"} if node.kind == "action" else {"S0", "F0"}
    go_on = "S" if isinstance(node, Sequence) else "F"  # the status on which the next child runs
    acc = outcomes(node.children[0])
    for child in node.children[1:]:
        after = outcomes(child)
        acc = {a for a in acc if a[0] != go_on} | {c if a[1] == "0" else c[0] + "A" for a in acc if a[0] == go_on for c in after}
    return acc


def never_fails(node) -> bool:
    """Whether a subtree succeeds on every tick (it runs an action on every path that
    does not fail first).  Under an unconditioned Fallback such a candidate ends the tick
    for all the candidates behind it, so extraction puts those that never fail last."""
    if isinstance(node, Sequence):
        return all(never_fails(c) for c in node.children)
    if isinstance(node, Fallback):
        return any(never_fails(c) for c in node.children)
    return node.kind == "action"


def weights_of(model) -> tuple:
    """(ω, θ) as plain data from a trained :class:`~btc.runtime.soft.SoftGraph`."""
    omega = {i: model.position_logits(i).detach().cpu().double().numpy() for i in model.omega_slice}
    theta = {s.index: model.site_params(s.index) for s in model.graph.sites}
    return omega, theta


def site_params(site: GSite, theta: dict) -> dict:
    values = theta[site.index]
    return {spec.name: np.array(values[spec.name], dtype=np.float64).reshape(spec.shape) for spec in site.node.params}


def catch_all(graph: DerivationGraph, task) -> Leaf:
    """``constant(a = default value)``: acts exactly as a tick that runs no action."""
    node = next((s.node for s in graph.sites if _is_stdlib_constant(s.node)), task.constant)
    return Leaf(node, {}, {"a": np.array(task.action.default_value(), dtype=np.float64)})


def search_catch_all_tree(graph: DerivationGraph, omega: dict, theta: dict, kept: tuple):
    """The root's likeliest production outside ``kept`` that is, extracted greedily with its
    trained θ, one action: the search's own unconditioned action (the module's docstring
    says why); None where there is none.  A production that is a structure is no candidate:
    its conditions were trained as part of a blend (measured on Reacher: a greedy
    ``fallback(Cond, BT, BT)`` behind the tree scored −13.94 where the default scored −7.91)."""
    probs = probabilities(graph, omega, 0)
    greedy = greedy_choice(graph, omega)
    for k in sorted(range(len(probs)), key=lambda i: (-probs[i], i)):
        if k in kept:
            continue
        tree = simplify(build(graph, theta, greedy, graph.positions[0].productions[k].body))
        if isinstance(tree, Leaf) and tree.kind == "action":
            return tree
    return None


def _is_stdlib_constant(node) -> bool:
    # User files cannot redefine a standard-library node, so the name identifies it.
    return node.name == "constant" and node.kind == "action" and not node.args
