"""Pruning the nodes that never ran: what is dropped, and that the action never changes
on the states that were counted."""

import numpy as np
from conftest import EXAMPLES
from test_extract import PID_PROGRAM, graph_and_theta, random_tree

from btc import compiler
from btc.runtime.tick import TreePolicy
from btc.runtime.train.prune import CountingPolicy, PruneReport, drop_unrun, prune
from btc.runtime.tree import Fallback, Leaf, Sequence, leaves, structure

HAND = compiler.load(str(EXAMPLES / "cartpole_hand.bt"))


def constant(task, values):
    return Leaf(task.constant, {}, {"a": np.array(values, dtype=np.float64)})


def test_a_catch_all_that_never_runs_is_dropped_and_the_score_is_the_same():
    task, hand = HAND.task, HAND.trees[0].root
    tree = Fallback([hand, constant(task, [0.0, 1.0])])
    pruned, report, score = prune(task, tree, episodes=2, seed=0)
    assert structure(pruned) == structure(hand)
    assert [(d.path, d.what, d.kind) for d in report.dropped] == [((1,), "constant", "action")]
    assert report.ticks == 1000 and score.mean == 500
    assert "never ran in 1000 ticks over 2 episodes" in report.lines()[0]
    _, again, _ = prune(task, pruned, episodes=2, seed=0)
    assert not again.dropped and "nothing dropped" in again.lines()[0]


def test_too_few_episodes_prune_nothing_and_say_so():
    """Below ``min_episodes`` nothing is dropped (synthesis asks for 20: with 3 episodes of
    Blackjack, 3 ticks, pruning dropped every action); the score is the same."""
    from btc.runtime.train.pipeline import PRUNE_EPISODES

    task, hand = HAND.task, HAND.trees[0].root
    tree = Fallback([hand, constant(task, [0.0, 1.0])])
    kept, report, score = prune(task, tree, episodes=2, seed=0, min_episodes=PRUNE_EPISODES)
    assert kept is tree and not report.dropped and score.mean == 500
    assert report.lines() == [
        f"pruning: skipped: 1000 ticks over 2 episodes are too few to tell which nodes never run (it prunes over {PRUNE_EPISODES} or more episodes)"
    ]


def test_a_branch_behind_a_condition_that_never_holds_is_dropped():
    task, hand = HAND.task, HAND.trees[0].root
    never = Leaf(
        hand.children[0].children[0].node, dict(hand.children[0].children[0].args), {"w": np.zeros(4), "b": np.array(-1.0)}
    )  # score −1: always fails
    tree = Fallback([Sequence([never, constant(task, [0.0, 1.0])]), hand])
    pruned, report, _ = prune(task, tree, episodes=1, seed=3)
    assert [(d.path, d.what) for d in report.dropped] == [((0, 1), "constant")]
    # seq(never) collapsed to the condition; a fallback splices the hand tree's children in.
    assert structure(pruned) == structure(Fallback([never, *hand.children]))


def test_counting_does_not_change_the_policy():
    task, hand = HAND.task, HAND.trees[0].root
    obs = np.random.default_rng(0).normal(size=(200, 4))
    plain, counting = TreePolicy(task, hand), CountingPolicy(task, hand)
    assert [plain.act(o) for o in obs] == [counting.act(o) for o in obs]
    assert counting.ticks == 200 and counting.counts[id(hand)] == 200


def test_pruning_never_changes_the_action_on_counted_states():
    program = compiler.load_text(PID_PROGRAM)
    graph, theta = graph_and_theta(program, 4)
    rng = np.random.default_rng(11)
    episodes = [rng.normal(size=(int(rng.integers(5, 30)), 3)) for _ in range(3)]
    dropped_any = 0
    for _ in range(80):
        tree = random_tree(rng, graph, theta, depth=4)
        counting = CountingPolicy(program.task, tree)
        before = []
        for episode in episodes:
            counting.reset()
            before += [counting.value(o) for o in episode]
        report = PruneReport(ticks=counting.ticks, episodes=len(episodes))
        pruned = drop_unrun(tree, counting.counts, report)
        dropped_any += bool(report.dropped)
        assert report.nodes_after <= report.nodes_before
        policy = TreePolicy(program.task, pruned)
        after = []
        for episode in episodes:
            policy.reset()
            after += [policy.value(o) for o in episode]
        np.testing.assert_array_equal(np.array(before), np.array(after))
        assert {id(l) for l in leaves(pruned)} <= {id(l) for l in leaves(tree)}
    assert dropped_any > 10
