"""Extraction (paper Algorithm 1) over hand-set ω on the CartPole grammar, the catch-all,
the simplification it applies, and the print → parse → tick round trip."""

import numpy as np
import pytest
import torch
from conftest import EXAMPLES

from btc import compiler
from btc.runtime.simplify import simplify
from btc.runtime.tick import Tick, TreePolicy, tick
from btc.runtime.train.config import Extract
from btc.runtime.train.extract import (
    acts_one_way,
    catch_all,
    choices,
    extract,
    greedy_with_condition,
    has_condition,
    never_fails,
    outcomes,
    reads_input,
    search_catch_all_tree,
)
from btc.runtime.tree import Fallback, Leaf, Sequence, Tree, leaves, structure

CARTPOLE = compiler.load(str(EXAMPLES / "cartpole.bt"))

PID_PROGRAM = """
task pendulum {
    env     = gym("Pendulum-v1")
    input s = obs as [cos_theta, sin_theta, theta_dot]
    actions = [torque]
}
grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(s)
    Act  := constant() | pid(s, goal = [1, 0, 0])
}
"""


def graph_and_theta(program, depth, seed=0):
    graph = compiler.lower(program.grammar, depth)
    rng = np.random.default_rng(seed)
    theta = {s.index: s.initial_params(rng) for s in graph.sites}
    for s in graph.sites:  # actions that differ, so that trees that differ act differently
        if s.node.name == "constant":
            theta[s.index]["a"] = rng.normal(size=s.node.param("a").shape)
    return graph, theta


def dominant_omega(graph, seed=0):
    rng = np.random.default_rng(seed)
    omega = {}
    for pos in graph.positions:
        if pos.n_choices > 1:
            logits = rng.normal(size=pos.n_choices)
            logits[rng.integers(pos.n_choices)] += 10.0
            omega[pos.index] = logits
    return omega


def actions(task, root, observations):
    policy = TreePolicy(task, root)
    policy.reset()
    return np.array([policy.value(o) for o in observations])


def observations(n, width, seed=0):
    return np.random.default_rng(seed).normal(size=(n, width))


@pytest.mark.parametrize("depth", [2, 3, 4])
def test_one_dominant_production_makes_fallback_extraction_greedy_plus_catch_all(depth):
    graph, theta = graph_and_theta(CARTPOLE, depth)
    omega = dominant_omega(graph, seed=depth)
    greedy = extract(graph, omega, theta, CARTPOLE.task, Extract("greedy"))
    fallback = extract(graph, omega, theta, CARTPOLE.task, Extract("fallback", 0.1, "ascending"))
    expected = simplify(Fallback([greedy, catch_all(graph, CARTPOLE.task)]))
    assert structure(fallback) == structure(expected)
    assert all(len(c.kept) == 1 for c in choices(graph, omega).values())


def tie_at_root(graph, gap):
    """At the root: seq(Cond, BT) and Act close, fallback(...) unlikely; elsewhere Act."""
    labels = [p.label for p in graph.root.productions]
    omega = {}
    for pos in graph.positions:
        if pos.n_choices > 1:
            omega[pos.index] = np.array([-10.0 if p.label != "Act" else 10.0 for p in pos.productions])
    p_act = 0.5
    probs = {"seq(Cond, BT)": p_act - gap, "Act": p_act, "fallback(Cond, BT, BT)": 1 - 2 * p_act + gap}
    omega[0] = np.log([probs[label] for label in labels])
    return omega, labels


@pytest.mark.parametrize("depth", [3, 4])
@pytest.mark.parametrize("order", ["ascending", "descending"])
def test_candidates_within_threshold_are_wrapped_in_a_fallback_in_order(depth, order):
    graph, theta = graph_and_theta(CARTPOLE, depth)
    omega, labels = tie_at_root(graph, gap=0.05)
    kept = choices(graph, omega, Extract("fallback", 0.1, order))[0].kept
    names = [labels[k] for k in kept]
    assert names == (["seq(Cond, BT)", "Act"] if order == "ascending" else ["Act", "seq(Cond, BT)"])

    root = extract(graph, omega, theta, CARTPOLE.task, Extract("fallback", 0.1, order))
    # Fallback([Fallback([seq, Act]), catch-all]), the inner Fallback spliced into the root;
    # in both orders the Act goes behind the seq, which it would otherwise shadow
    assert isinstance(root, Fallback) and len(root.children) == 3
    first, second, last = root.children
    assert isinstance(first, Sequence) and isinstance(second, Leaf) and second.node.name == "constant"
    assert isinstance(last, Leaf) and last.node.name == "constant" and not last.args
    np.testing.assert_array_equal(last.params["a"], CARTPOLE.task.action.default_value())


def test_a_gap_beyond_threshold_keeps_one_candidate():
    graph, theta = graph_and_theta(CARTPOLE, 3)
    omega, labels = tie_at_root(graph, gap=0.15)
    assert [labels[k] for k in choices(graph, omega, Extract("fallback", 0.1, "ascending"))[0].kept] == ["Act"]
    assert choices(graph, omega, Extract("fallback", 0.2, "ascending"))[0].kept == (0, 2)


def test_threshold_one_keeps_every_production_and_shares_no_arrays():
    graph, theta = graph_and_theta(CARTPOLE, 3)
    omega = {pos.index: np.zeros(pos.n_choices) for pos in graph.positions if pos.n_choices > 1}
    chosen = choices(graph, omega, Extract("fallback", 1.0, "ascending"))
    assert set(chosen) == set(range(len(graph.positions)))  # every position reached
    root = extract(graph, omega, theta, CARTPOLE.task, Extract("fallback", 1.0, "ascending"))
    arrays = [v for leaf in leaves(root) for v in leaf.params.values()]
    assert len({id(a) for a in arrays}) == len(arrays)
    assert not any(a is v for a in arrays for params in theta.values() for v in params.values())


def test_candidates_that_never_fail_go_behind_those_that_can():
    program = compiler.load(str(EXAMPLES / "cartpole_hand.bt"))
    cond, push_right, push_left = leaves(program.trees[0].root)
    assert never_fails(push_left) and not never_fails(cond)
    assert not never_fails(Sequence([cond, push_right])) and never_fails(Sequence([push_right, push_left]))
    assert never_fails(Fallback([cond, push_left])) and not never_fails(Fallback([cond, cond]))
    graph, theta = graph_and_theta(CARTPOLE, 3)
    omega, labels = tie_at_root(graph, gap=0.05)  # Act, then seq kept at the root
    kept = [labels[k] for k in choices(graph, omega, Extract("fallback", 0.1, "descending"))[0].kept]
    assert kept[0] == "Act"
    root = extract(graph, omega, theta, CARTPOLE.task, Extract("fallback", 0.1, "descending"))
    tick_order = [never_fails(c) for c in root.children]
    assert tick_order == sorted(tick_order) and tick_order[-1]  # every candidate can run


def near_tie_search(act: float, fallback: float, seed: int = 1, program=None, action: str | None = None):
    """A SearchResult of ``program`` (default: CartPole) whose root is a near-tie of Act
    and fallback(Cond, BT, BT) (its BTs Act, so it never fails), every other position Act
    (and the production labelled ``action`` at Act's positions); θ drawn from ``seed``."""
    import btc
    from btc.runtime.train.pipeline import SearchResult

    model = btc.soft_model(program or EXAMPLES / "cartpole.bt", depth=3)
    rng = np.random.default_rng(seed)
    omega, labels = tie_at_root(model.graph, gap=0.05)
    probs = {"seq(Cond, BT)": 1 - act - fallback, "Act": act, "fallback(Cond, BT, BT)": fallback}
    omega[0] = np.log([probs[label] for label in labels])
    for pos in model.graph.positions:
        if action is not None and pos.nonterminal == "Act":
            omega[pos.index] = np.array([10.0 if p.label == action else -10.0 for p in pos.productions])
    with torch.no_grad():
        for site in model.graph.sites:
            group, row = model.site_row[site.index]
            for value in model.theta[f"g{group}"].values():
                value[row] = torch.as_tensor(rng.normal(size=value[row].shape), dtype=value.dtype)
        for index, logits in omega.items():
            model.omega[model.omega_slice[index]] = torch.as_tensor(logits, dtype=model.omega.dtype)
    return SearchResult(model.graph, model)


def test_a_near_tie_that_runs_no_condition_is_scored_against_greedy_extraction():
    """In ascending order the Act (0.45) comes before the fallback (0.54) and ends every
    tick: the extracted tree is a constant policy, so greedy extraction's tree, which acts
    on its condition, is scored against it on the selection episodes and the better kept."""
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.pipeline import checked_extraction, extract_tree

    config = SynthConfig()
    labels = ["fallback(threshold = 0.1, order = ascending), which runs no condition", "greedy()"]
    notes = []
    # greedy better; worse (seed 7's greedy tree takes one action on every tick: it is not a challenger)
    for seed, scores, structured in ((1, [9.2, 21.3], True), (9, [9.4, 9.2], False)):
        result = near_tie_search(act=0.45, fallback=0.54, seed=seed)
        assert not has_condition(extract_tree(CARTPOLE.task, config, result).root)
        out = checked_extraction(CARTPOLE.task, config, result, 20_000, 4_000)
        assert [label for label, _ in out.candidates] == labels
        assert [round(s.mean, 2) for _, s in out.candidates] == scores
        assert has_condition(out.tree.root) == structured and out.score is out.candidates[structured][1]
        notes.append(out.note)
        # with no stage after extraction to pay for the episodes, the extracted tree stays
        kept = checked_extraction(CARTPOLE.task, config, result, 0, 0)
        assert not has_condition(kept.tree.root) and kept.candidates == []
    assert notes == [
        "greedy(): fallback(threshold = 0.1, order = ascending) ran no condition, and this tree was ahead of it"
        " by +12.10 ± 1.00 over 10 paired episodes",
        "fallback(threshold = 0.1, order = ascending), which runs no condition: greedy()'s tree -0.20 ± 0.44 over 10"
        " paired episodes, not two standard errors ahead",
    ]


def test_a_constant_likeliest_architecture_is_challenged_by_the_likeliest_structure():
    """Act at 0.94, the fallback at 0.05: both extractions keep only the Act, so greedy
    extraction's tree under the root's fallback challenges it."""
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.pipeline import checked_extraction

    out = checked_extraction(CARTPOLE.task, SynthConfig(), near_tie_search(act=0.94, fallback=0.05), 20_000, 4_000)
    challenger = "greedy() under the root's fallback(Cond, BT, BT) (0.05)"
    assert [label for label, _ in out.candidates] == ["fallback(threshold = 0.1, order = ascending), which runs no condition", challenger]
    assert [round(s.mean, 2) for _, s in out.candidates] == [9.2, 21.3] and has_condition(out.tree.root)
    assert out.note == (
        f"{challenger}: fallback(threshold = 0.1, order = ascending) ran no condition, and this tree was ahead of it"
        " by +12.10 ± 1.00 over 10 paired episodes"
    )


def test_a_tree_with_conditions_a_closed_loop_one_or_a_grammar_without_conditions_is_not_scored():
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.pipeline import checked_extraction, extract_tree

    out = checked_extraction(CARTPOLE.task, SynthConfig(), near_tie_search(act=0.54, fallback=0.45), 20_000, 4_000)
    assert has_condition(out.tree.root) and out.candidates == [] and out.env_steps == 0
    # Act likeliest by far: a pid action reads the inputs and stays; a constant one is challenged
    pendulum = compiler.load_text(PID_PROGRAM)
    for action, challenged in (("pid(s, [1, 0, 0])", False), ("constant()", True)):
        result = near_tie_search(act=0.94, fallback=0.05, program=pendulum, action=action)
        out = checked_extraction(pendulum.task, SynthConfig(), result, 20_000, 4_000)
        plain = extract_tree(pendulum.task, SynthConfig(), result).root
        assert not has_condition(plain) and reads_input(plain) != challenged
        assert [label for label, _ in out.candidates][1:] == (
            ["greedy() under the root's fallback(Cond, BT, BT) (0.05)"] if challenged else []
        )
    graph, theta = graph_and_theta(compiler.load_text(NO_CONDITIONS), 3)
    assert greedy_with_condition(graph, dominant_omega(graph), theta) is None


NO_CONDITIONS = """
task cartpole {
    env     = gym("CartPole-v1")
    input x = obs
}
grammar {
    BT  := seq(Act, BT) | Act
    Act := constant()
}
synth { depth = 3 }
"""


def test_has_condition_counts_the_conditions_a_tick_can_reach():
    program = compiler.load(str(EXAMPLES / "cartpole_hand.bt"))
    cond, push_right, push_left = leaves(program.trees[0].root)
    assert has_condition(cond) and not has_condition(push_left)
    assert has_condition(Sequence([push_right, cond])) and has_condition(Fallback([cond, push_left]))
    assert not has_condition(Fallback([push_left, Sequence([cond, push_right])]))  # behind an action: never ticked


def test_the_catch_all_changes_no_action():
    graph, theta = graph_and_theta(CARTPOLE, 4)
    omega = dominant_omega(graph, seed=1)
    greedy = extract(graph, omega, theta, CARTPOLE.task, Extract("greedy"))
    obs = observations(300, 4)
    with_catch_all = Fallback([greedy, catch_all(graph, CARTPOLE.task)])
    np.testing.assert_array_equal(
        CARTPOLE.task.action.to_env(actions(CARTPOLE.task, greedy, obs)),
        CARTPOLE.task.action.to_env(actions(CARTPOLE.task, with_catch_all, obs)),
    )


def seq_likeliest_at_root(graph, act: float):
    """At the root: seq(Cond, BT) likeliest (0.6, kept alone at λ = 0.1), Act at ``act``,
    fallback(Cond, BT, BT) at the rest; elsewhere Act."""
    labels = [p.label for p in graph.root.productions]
    omega = {
        i: np.array([10.0 if p.label == "Act" else -10.0 for p in pos.productions])
        for i, pos in enumerate(graph.positions)
        if pos.n_choices > 1
    }
    probs = {"seq(Cond, BT)": 0.6, "Act": act, "fallback(Cond, BT, BT)": 0.4 - act}
    omega[0] = np.log([probs[label] for label in labels])
    return omega, labels


@pytest.mark.parametrize("act", [0.3, 0.1])  # Act second; Act behind a fallback(…) that acts greedily
def test_the_search_catch_all_is_the_roots_likeliest_unkept_action_with_its_trained_parameters(act):
    graph, theta = graph_and_theta(CARTPOLE, 3)
    omega, labels = seq_likeliest_at_root(graph, act)
    act = graph.root.productions[labels.index("Act")].body  # a reference to the Act position
    site = graph.positions[act.position].productions[0].body
    catch = search_catch_all_tree(graph, omega, theta, choices(graph, omega)[0].kept)
    assert isinstance(catch, Leaf) and catch.node is site.node
    np.testing.assert_array_equal(catch.params["a"], theta[site.index]["a"])
    assert search_catch_all_tree(graph, omega, theta, tuple(range(len(labels)))) is None  # every production kept

    root = extract(graph, omega, theta, CARTPOLE.task, search_catch_all=True)
    assert isinstance(root, Fallback) and root.children[-1].params["a"].tolist() == theta[site.index]["a"].tolist()
    default = extract(graph, omega, theta, CARTPOLE.task)
    assert structure(Fallback(default.children[:-1])) == structure(Fallback(root.children[:-1]))
    # the two trees differ only on the ticks in which the kept tree runs no action
    obs = observations(300, 4)
    kept_only = Fallback(default.children[:-1])
    acted = []
    for o in obs:
        t = Tick(CARTPOLE.task.input_values(o), {}, {})
        tick(kept_only, t)
        acted.append(t.action is not None)
    acted = np.array(acted)
    assert acted.any() and not acted.all()
    a, b = actions(CARTPOLE.task, default, obs), actions(CARTPOLE.task, root, obs)
    np.testing.assert_array_equal(a[acted], b[acted])


def test_a_tree_that_never_fails_keeps_the_default_catch_all():
    graph, theta = graph_and_theta(CARTPOLE, 3)
    omega, _ = tie_at_root(graph, gap=0.3)  # Act alone kept at the root
    plain, searched = (extract(graph, omega, theta, CARTPOLE.task, search_catch_all=s) for s in (False, True))
    assert structure(plain) == structure(searched)


def random_tree(rng, graph, theta, depth):
    """A random tree over the graph's call sites, with nested and one-child controls."""
    conds = [s for s in graph.sites if s.node.kind == "condition"]
    acts = [s for s in graph.sites if s.node.kind == "action"]
    if depth == 0 or rng.random() < 0.25:
        pool = conds if rng.random() < 0.5 else acts
        site = pool[rng.integers(len(pool))]
        return Leaf(site.node, dict(site.args), {k: np.array(v) for k, v in theta[site.index].items()})
    kind = Sequence if rng.random() < 0.5 else Fallback
    return kind([random_tree(rng, graph, theta, depth - 1) for _ in range(rng.integers(0, 4))])


def test_simplify_keeps_the_hard_semantics_on_random_trees_with_history():
    program = compiler.load_text(PID_PROGRAM)
    graph, theta = graph_and_theta(program, 4)
    rng = np.random.default_rng(7)
    obs = observations(40, 3, seed=3)
    for _ in range(60):
        tree = random_tree(rng, graph, theta, depth=4)
        simple = simplify(tree)
        assert [id(l) for l in leaves(simple)] == [id(l) for l in leaves(tree)]
        np.testing.assert_array_equal(actions(program.task, tree, obs), actions(program.task, simple, obs))


@pytest.mark.parametrize("depth", [2, 3, 4])
@pytest.mark.parametrize("method", [Extract("greedy"), Extract("fallback", 0.3, "ascending"), Extract("fallback", 0.3, "descending")])
def test_extracted_tree_prints_parses_back_and_ticks_the_same(depth, method):
    graph, theta = graph_and_theta(CARTPOLE, depth)
    rng = np.random.default_rng(depth)
    omega = {p.index: rng.normal(scale=0.3, size=p.n_choices) for p in graph.positions if p.n_choices > 1}
    root = extract(graph, omega, theta, CARTPOLE.task, method)
    text = compiler.program_text(CARTPOLE.task_text, CARTPOLE.user_node_texts(), Tree("cartpole", root))
    loaded = compiler.load_text(text).trees[0]
    assert structure(loaded.root) == structure(root)
    obs = observations(200, 4, seed=depth)
    np.testing.assert_array_equal(actions(CARTPOLE.task, root, obs), actions(CARTPOLE.task, loaded.root, obs))


def test_pid_grammar_extraction_round_trips_with_history():
    program = compiler.load_text(PID_PROGRAM)
    graph, theta = graph_and_theta(program, 4)
    omega = {p.index: np.zeros(p.n_choices) for p in graph.positions if p.n_choices > 1}
    root = extract(graph, omega, theta, program.task, Extract("fallback", 0.01, "ascending"))
    assert any(leaf.node.name == "pid" for leaf in leaves(root))
    text = compiler.program_text(program.task_text, program.user_node_texts(), Tree("pendulum", root))
    loaded = compiler.load_text(text).trees[0]
    obs = observations(50, 3, seed=5)
    np.testing.assert_array_equal(actions(program.task, root, obs), actions(program.task, loaded.root, obs))


@pytest.mark.parametrize("depth", [2, 3, 4])
def test_greedy_extraction_acts_as_the_soft_graph_does_at_low_temperature(depth):
    import torch

    from btc.runtime.train.extract import weights_of
    from btc.runtime.train.soft import SoftGraph
    from btc.runtime.train.torch_ops import torch_ops

    graph = compiler.lower(CARTPOLE.grammar, depth)
    model = SoftGraph(graph, CARTPOLE.task, temperature=1e-7, seed=depth, dtype=torch.float64)
    with torch.no_grad():  # a one-hot ω: one production at +50, the rest at −50
        pick = np.random.default_rng(depth)
        for index in model.omega_slice:
            logits = np.full(graph.positions[index].n_choices, -50.0)
            logits[pick.integers(logits.size)] = 50.0
            model.omega[model.omega_slice[index]] = torch.as_tensor(logits)
        for params in model.theta.values():
            if "a" in params:
                params["a"].normal_(generator=torch.Generator().manual_seed(depth))
    omega, theta = weights_of(model)
    root = extract(graph, omega, theta, CARTPOLE.task, Extract("greedy"))
    obs = observations(300, 4, seed=depth)
    with torch.no_grad():
        soft = model(CARTPOLE.task.input_values(torch.as_tensor(obs), torch_ops())).numpy()
    hard = actions(CARTPOLE.task, root, obs)
    np.testing.assert_array_equal(soft.argmax(-1), hard.argmax(-1))


def test_extraction_is_checked_by_hard_rollouts():
    """select_extraction scores each distinct candidate (the extract method and greedy, on
    the search's best and final parameters) on the selection episodes and keeps the best;
    a budget too small for one candidate leaves the extract method's tree, unscored."""
    import btc
    from btc.runtime.evaluate import run_episodes
    from btc.runtime.train.pipeline import SELECTION_EPISODES, SELECTION_SEED, extract_tree, search, select_extraction

    program = btc.load(EXAMPLES / "cartpole.bt")
    config = btc.configure(program, search=4000)
    result = search(compiler.lower(program.grammar, config.depth), program.task, config)
    unscored = select_extraction(program.task, config, result, budget=5, extra=0)
    assert unscored.score is None and unscored.candidates == [] and unscored.env_steps <= 5
    result.model.load_state_dict(result.states["best"], strict=False)
    assert structure(unscored.tree.root) == structure(extract_tree(program.task, config, result).root)

    one = select_extraction(program.task, config, result, budget=100_000, extra=0)
    assert len(one.candidates) == 1 and one.env_steps == one.score.steps
    chosen = select_extraction(program.task, config, result, budget=100_000, extra=100_000)
    labels = [label for label, _ in chosen.candidates]
    assert labels[0] == "fallback(threshold = 0.1, order = ascending) on the search's best parameters"
    assert len(labels) == len(set(labels)) >= 2 and any("greedy()" in label for label in labels)
    means = [score.mean for _, score in chosen.candidates]
    assert chosen.score is chosen.candidates[means.index(max(means))][1]
    assert chosen.env_steps == sum(score.steps for _, score in chosen.candidates)
    again = run_episodes(TreePolicy(program.task, chosen.tree.root), program.task, SELECTION_EPISODES, SELECTION_SEED)
    assert again.returns == chosen.score.returns


def test_extraction_selection_without_fine_tuning_is_paid_for_by_polishing():
    """With no fine-tuning the selection episodes come out of polishing's budget; the
    extract stage reports the tree it chose, and the whole run stays within its budget."""
    import btc

    synthesis = btc.synthesize(EXAMPLES / "cartpole.bt", search=2000, finetune=0, polish=4000, eval_episodes=2, select_extraction=1)
    run = synthesis.run
    assert run.extraction.env_steps > 0 and len(run.extraction.candidates) >= 2
    assert run.polished is not None and run.extraction.env_steps + run.polished.env_steps <= 4000
    assert run.env_steps <= synthesis.config.total_steps
    stages = [s.stage for s in run.stages]
    assert stages == ["search", "extract", "polish", "final"]
    extract_report = run.stages[1]
    assert extract_report.hard is run.extraction.score and "the best of" in extract_report.note


def test_selection_also_tries_wider_thresholds():
    """Where the root's two likeliest productions are 0.1 to 0.2 apart, the extract method
    at λ = 0.1 keeps one and λ = 0.2 both: a second structure, scored beside the first."""
    import math

    import torch

    import btc
    from btc.runtime.train.pipeline import search, select_extraction

    program = btc.load(EXAMPLES / "cartpole.bt")
    config = btc.configure(program, search=2000)
    result = search(compiler.lower(program.grammar, config.depth), program.task, config)
    root = result.model.omega_slice[0]
    for state in result.states.values():
        state["omega"][root] = torch.tensor([math.log(0.55), math.log(0.40), math.log(0.05)])
    chosen = select_extraction(program.task, config, result, budget=1_000_000, extra=1_000_000)
    labels = [label for label, _ in chosen.candidates]
    assert labels[0] == "fallback(threshold = 0.1, order = ascending) on the search's best parameters"
    assert "fallback(threshold = 0.2, order = ascending) on the search's best parameters" in labels


def test_catch_all_one_keeps_whichever_catch_all_the_hard_tree_scores_better():
    """catch_all = 1: where the search's catch-all applies, the extracted tree with the
    default catch-all and with the search's are scored on the selection episodes, the
    better kept; where the kept tree never fails there is one tree and nothing is scored."""
    import math

    import torch

    import btc
    from btc.runtime.train.pipeline import choose_catch_all, extract_tree, search

    program = btc.load(EXAMPLES / "cartpole.bt")
    config = btc.configure(program, search=2000, catch_all=1)
    result = search(compiler.lower(program.grammar, config.depth), program.task, config)
    root = result.model.omega_slice[0]
    labels = [p.label for p in compiler.lower(program.grammar, config.depth).root.productions]
    probs = {"seq(Cond, BT)": 0.6, "fallback(Cond, BT, BT)": 0.1, "Act": 0.3}  # seq kept alone
    with torch.no_grad():
        result.model.omega[root] = torch.tensor([math.log(probs[label]) for label in labels])
    chosen = choose_catch_all(program.task, config, result, budget=1_000_000, extra=1_000_000)
    assert [label for label, _ in chosen.candidates] == ["the default catch-all", "the search's catch-all"]
    (_, plain), (_, searched) = chosen.candidates
    assert chosen.score is (searched if searched.mean > plain.mean else plain)
    assert chosen.env_steps == plain.steps + searched.steps
    unscored = choose_catch_all(program.task, config, result, budget=5, extra=0)
    assert unscored.score is None and structure(unscored.tree.root) == structure(extract_tree(program.task, config, result).root)

    probs = {"seq(Cond, BT)": 0.2, "fallback(Cond, BT, BT)": 0.1, "Act": 0.7}  # Act kept: the tree never fails
    with torch.no_grad():
        result.model.omega[root] = torch.tensor([math.log(probs[label]) for label in labels])
    alone = choose_catch_all(program.task, config, result, budget=1_000_000, extra=1_000_000)
    assert alone.candidates == [] and alone.env_steps == 0


def test_selection_with_catch_all_also_scores_each_tree_with_the_searchs_catch_all():
    """select_extraction and catch_all together: the search's catch-all is a candidate
    beside each method's tree (catch_all is not dropped when selection is on)."""
    import math

    import torch

    import btc
    from btc.runtime.train.pipeline import search, select_extraction

    program = btc.load(EXAMPLES / "cartpole.bt")
    config = btc.configure(program, search=2000, catch_all=1, select_extraction=1)
    result = search(compiler.lower(program.grammar, config.depth), program.task, config)
    root = result.model.omega_slice[0]
    labels = [p.label for p in compiler.lower(program.grammar, config.depth).root.productions]
    probs = {"seq(Cond, BT)": 0.6, "fallback(Cond, BT, BT)": 0.1, "Act": 0.3}  # seq kept alone: the tree can idle
    for state in result.states.values():
        state["omega"][root] = torch.tensor([math.log(probs[label]) for label in labels])
    chosen = select_extraction(program.task, config, result, budget=1_000_000, extra=1_000_000)
    names = [label for label, _ in chosen.candidates]
    assert "fallback(threshold = 0.1, order = ascending) on the search's best parameters, the search's catch-all" in names


def test_final_parameters_replace_the_best_only_where_ahead_beyond_noise():
    """extract_final: the final parameters' tree replaces the best ones' where it is ahead
    by two standard errors on the paired selection episodes (a trained tree against the
    search's random start), and not where it is behind (the first ten episodes then
    decide); the kept tree's score is its first ten episodes, every step counted."""
    import btc
    from btc.runtime.evaluate import run_episodes
    from btc.runtime.train.pipeline import SELECTION_EPISODES, SELECTION_SEED, challenge_final, perturb_nodes, search, search_model

    program = btc.load(EXAMPLES / "cartpole.bt")
    config = btc.configure(program, search=6000)
    graph = compiler.lower(program.grammar, config.depth)
    result = search(graph, program.task, config)
    start = search_model(graph, program.task, config)
    perturb_nodes(start, {"action": config.action_noise, "condition": config.condition_noise}, config.seed)
    trained, untrained = result.states["final"], {k: v.detach().clone() for k, v in start.state_dict().items()}

    result.states.update(best=untrained, final=trained)
    result.model.load_state_dict(untrained, strict=False)
    won = challenge_final(program.task, config, result, budget=100_000, extra=100_000)
    (_, first), (_, second) = won.candidates
    assert second.mean > first.mean and won.score is second
    assert "on the search's final parameters: ahead of its best parameters' tree by +" in won.note
    assert won.env_steps == first.steps + second.steps  # ahead at once: one round
    again = run_episodes(TreePolicy(program.task, won.tree.root), program.task, SELECTION_EPISODES, SELECTION_SEED)
    assert again.returns == won.score.returns
    assert all(torch.equal(v, trained[k]) for k, v in result.model.state_dict().items() if k in trained)

    result.states.update(best=trained, final=untrained)
    result.model.load_state_dict(trained, strict=False)
    lost = challenge_final(program.task, config, result, budget=100_000, extra=100_000)
    assert lost.score is lost.candidates[0][1] and lost.tree is not won.tree
    assert structure(lost.tree.root) == structure(won.tree.root)
    assert "on the search's best parameters: the final parameters' tree -" in lost.note and "10 paired episodes" in lost.note

    result.states.update(final=trained)
    same = challenge_final(program.task, config, result, budget=100_000, extra=100_000)
    assert same.candidates == [] and same.env_steps == 0 and same.score is None


def cartpole_leaf(kind: str, value) -> Leaf:
    """A CartPole condition with bias ``value`` (its weights 0) or a constant action ``value``."""
    graph = compiler.lower(CARTPOLE.grammar, 2)
    site = next(s for s in graph.sites if s.node.kind == kind)
    params = {"w": np.zeros(4), "b": np.array(float(value))} if kind == "condition" else {"a": np.array(value, dtype=float)}
    return Leaf(site.node, dict(site.args), params)


def test_a_tree_whose_every_tick_takes_one_action_acts_one_way():
    """Conditions route it, but every action a tick reaches, and the default where a tick
    can run none, have the same argmax: an open-loop policy."""
    cond = cartpole_leaf("condition", 1.0)
    left, left_too, right = (cartpole_leaf("action", a) for a in ([2.0, 1.0], [0.5, -3.0], [0.0, 1.0]))
    task = CARTPOLE.task  # its default action, where a tick runs none, is push_left
    assert acts_one_way(Fallback([Sequence([cond, left]), left_too]), task)
    assert not acts_one_way(Fallback([Sequence([cond, left]), right]), task)
    assert acts_one_way(Sequence([cond, left]), task)  # a failing cond runs none: the default, push_left too
    assert not acts_one_way(Sequence([cond, right]), task)
    assert not acts_one_way(Fallback([cond, right]), task)  # a cond that holds ends the tick with no action
    assert acts_one_way(Fallback([right, cond]), task)  # ... unless it is never reached
    assert outcomes(Fallback([Sequence([cond, left]), right])) == {"SA"}
    assert outcomes(Sequence([cond, Fallback([cond, left])])) == {"F0", "S0", "SA"}
    linear = compiler.load_text(CARTPOLE.source.text.replace("Act  := constant()", "Act  := linear(x)"))
    site = next(s for s in compiler.lower(linear.grammar, 2).sites if s.node.name == "linear")
    reads_x = Leaf(site.node, dict(site.args), site.initial_params(np.random.default_rng(0)))  # an action that reads x
    assert not acts_one_way(Fallback([Sequence([cond, reads_x]), left]), task)


def test_an_extracted_tree_that_takes_one_action_on_every_tick_is_challenged():
    """The root a three-way tie (seq 0.31, Act 0.33, fallback 0.36): in ascending order the
    Act, which never fails, ends every tick the seq's subtree leaves, so where both take
    the same action the tree takes one action on every tick though it reaches conditions;
    greedy extraction's tree, which acts on its condition, challenges it (and where it too
    takes one action, nothing does)."""
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.extract import weights_of
    from btc.runtime.train.pipeline import checked_extraction, extract_tree

    config = SynthConfig()
    challenged = []
    for seed in range(1, 14):
        result = near_tie_search(act=0.33, fallback=0.36, seed=seed)
        plain = extract_tree(CARTPOLE.task, config, result).root
        greedy = greedy_with_condition(result.graph, *weights_of(result.model))[1]
        out = checked_extraction(CARTPOLE.task, config, result, 20_000, 4_000)
        assert has_condition(plain)
        if acts_one_way(plain, CARTPOLE.task) and not acts_one_way(greedy, CARTPOLE.task):
            assert [label for label, _ in out.candidates] == [
                "fallback(threshold = 0.1, order = ascending), which takes one action on every tick",
                "greedy()",
            ]
            challenged.append(seed)
        else:
            assert out.candidates == []
    assert challenged == [9, 10, 12, 13]
