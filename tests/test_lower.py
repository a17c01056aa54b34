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


GRAMMARS = [
    """grammar {
        BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
        Cond := affine(x)
        Act  := constant()
    }""",
    """grammar {
        BT  := seq(affine(x), fallback(Act, BT)) | Act | Sub
        Sub := fallback(seq(Act, Act, BT), Act) | constant()
        Act := constant() | affine(x) | seq(Act)
    }""",
    """grammar {
        A := seq(B, B, fallback(B, A)) | B
        B := C | fallback(affine(x), C)
        C := constant()
    }""",
    """grammar {
        Top := seq(Leaf, Leaf) | Leaf
        Leaf := constant() | affine(x)
    }""",
]


@pytest.mark.parametrize("grammar", GRAMMARS)
def test_graph_size_is_counted_as_lowering_builds_it(grammar):
    from btc.compiler._grammar_check import graph_size

    program = load_text(TASK + grammar)
    for d in range(1, 8):
        graph = lower(program.grammar, d)
        size = graph_size(program.grammar, d)
        assert (size.positions, size.sites, size.arch_params, size.node_params) == (
            len(graph.positions),
            len(graph.sites),
            graph.n_arch_params(),
            graph.n_node_params(),
        )
        assert size.params == graph.n_params()
    if grammar is GRAMMARS[3]:  # no recursion: the count stops where the sizes stop growing
        assert graph_size(program.grammar, 10**9) == graph_size(program.grammar, 3)


def test_a_depth_too_large_is_refused_before_the_graph_is_built():
    import time

    from btc.compiler import CompileError

    text = TASK + GRAMMARS[0] + "\nsynth {\n    depth = 40\n}\n"
    start = time.perf_counter()
    with pytest.raises(CompileError) as info:
        load_text(text, "deep.bt")
    assert time.perf_counter() - start < 5
    assert (info.value.line, info.value.col) == (11, 13)
    assert "the largest depth that fits is 15" in info.value.message
    # the bounds are settings; at the largest depth that fits the graph is built
    program = load_text(text.replace("depth = 40", "depth = 15"), "deep.bt")
    assert len(lower(program.grammar, 15).positions) <= 100_000

    def message(text):
        with pytest.raises(CompileError) as info:
            load_text(text, "deep.bt")
        return info.value.message

    assert message(text.replace("depth = 40", "depth = 3\n    max_positions = 16")) == (
        "depth 3 makes a derivation graph of 17 positions (more than max_positions = 16); "
        "the largest depth that fits is 2: lower depth, or raise max_positions"
    )
    assert message(text.replace("depth = 40", "depth = 3\n    max_parameters = 30")) == (
        "depth 3 makes a derivation graph of 38 parameters (more than max_parameters = 30); "
        "the largest depth that fits is 2: lower depth, or raise max_parameters"
    )
    assert message(text.replace("depth = 40", "max_positions = 1")) == (
        "depth 3 makes a derivation graph of 17 positions (more than max_positions = 1); "
        "no depth fits, not even 1, the least at which 'BT' derives a tree: simplify the grammar, or raise max_positions"
    )
    assert message(text.replace("depth = 40", "depth = 1000000")) == (
        "depth 1000000 makes a derivation graph of more than 163,837 positions (already at depth 16); "
        "the largest depth that fits is 15: lower depth, or raise max_positions"
    )
