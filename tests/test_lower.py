"""Lowering: grammar → derivation graph, with node sharing and depth pruning."""

import pytest
from conftest import EXAMPLES

from btc.compiler import load, load_text, lower
from btc.runtime.graph import GControl, GRef, GSite

TASK = """task t {
    env     = gym("CartPole-v1")
    input x = obs
}
"""


@pytest.mark.parametrize("d", range(1, 7))
def test_paper_grammar_sizes_follow_the_closed_form(d):
    """BT := seq(Cond, BT) | fallback(Cond, BT, BT) | Act on CartPole (affine: 5 θ,
    constant: 2 θ).  With node sharing a BT position below the bound has children Cond,
    BT#0, BT#1 and Act, so there are 2^d − 1 BT positions and the graph grows as 2^d."""
    graph = lower(load(str(EXAMPLES / "cartpole.bt")).grammar, d)
    bt = 2**d - 1
    inner = 2 ** (d - 1) - 1  # BT positions that still have a choice
    assert len(graph.positions) == bt + inner + bt  # BT, Cond, Act positions
    assert len(graph.sites) == inner + bt
    assert graph.n_arch_params() == 3 * inner
    assert graph.n_node_params() == 5 * inner + 2 * bt


def test_children_are_shared_between_productions():
    graph = lower(load(str(EXAMPLES / "cartpole.bt")).grammar, 3)
    root = graph.root
    seq, fallback, act = (p.body for p in root.productions)
    assert seq.children[0].position == fallback.children[0].position  # Cond#0
    assert seq.children[1].position == fallback.children[1].position  # BT#0
    assert fallback.children[2].position not in (c.position for c in seq.children)
    assert isinstance(act, GRef) and graph.positions[act.position].level == root.level


def test_productions_that_cannot_finish_are_pruned():
    graph = lower(load(str(EXAMPLES / "cartpole.bt")).grammar, 3)
    deepest = [p for p in graph.positions if p.nonterminal == "BT" and p.level == 3]
    assert deepest and all([q.label for q in p.productions] == ["Act"] for p in deepest)
    assert max(p.level for p in graph.positions) == 3


def test_nested_control_patterns_and_direct_calls():
    program = load_text(
        TASK
        + """
    grammar {
        BT  := seq(affine(x), fallback(Act, BT)) | Act
        Act := constant()
    }
    synth { depth = 3 }
    """
    )
    graph = lower(program.grammar, 3)
    top = graph.root.productions[0].body
    assert isinstance(top, GControl) and isinstance(top.children[0], GSite)
    inner = top.children[1]
    assert isinstance(inner, GControl) and inner.kind == "fallback"
    bt_child = graph.positions[inner.children[1].position]
    assert bt_child.level == 3 and [p.label for p in bt_child.productions] == ["Act"]


def test_every_site_has_its_own_parameters():
    graph = lower(load(str(EXAMPLES / "pendulum.bt")).grammar, 4)
    assert len({id(s) for s in graph.sites}) == len(graph.sites)
    assert [s.index for s in graph.sites] == list(range(len(graph.sites)))
    kinds = {s.node.name for s in graph.sites}
    assert kinds == {"affine", "constant", "pid"}
