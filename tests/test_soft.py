"""The soft semantics (runtime/soft.py) against the hard one (runtime/tick.py): at a
temperature near 0 and one-hot ω the derivation graph acts exactly as the tree the
interpreter ticks, history features included.  Plus gradients and graph sizes.
Budget: about 15 s."""

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import TASKS, program, trees

from btc.compiler import load_text, lower
from btc.runtime.expr import evaluate
from btc.runtime.features import HistoryFeatures
from btc.runtime.tick import TreePolicy
from btc.runtime.train.soft import SoftGraph, graph_from_tree, tree_of
from btc.runtime.train.torch_ops import torch_ops
from btc.runtime.tree import Leaf, leaves

T_HARD = 1e-9
MARGIN = 50 * T_HARD  # condition scores closer to 0 than this are not decided by σ(c/T)


@pytest.fixture(autouse=True)
def float64():
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)  # expression constants too, so numpy and torch agree
    yield
    torch.set_default_dtype(old)


def sequences(rng, task, batch: int, ticks: int) -> np.ndarray:
    """[ticks, batch, obs]: a few states in a row per episode, so history matters."""
    return rng.normal(0.0, 2.0, size=(ticks, batch, *task.obs_shape))


def decided(conditions, task, obs) -> np.ndarray:
    """Rows whose condition scores are all clear of 0 (where σ(c/T) is 0 or 1)."""
    inputs = task.input_values(obs)
    ok = np.ones(len(obs), dtype=bool)
    for node, args, params in conditions:
        score = node.evaluate({k: evaluate(e, inputs) for k, e in args.items()}, params, {})
        ok &= np.abs(np.broadcast_to(score, ok.shape)) > MARGIN
    return ok


def soft_values(model, graph, task, obs_seq) -> np.ndarray:
    features = HistoryFeatures([(s.node, s.args) for s in graph.sites])
    out = []
    for obs in obs_seq:
        hist = features.step(task.input_values(obs))
        inputs = task.input_values(torch.as_tensor(obs), torch_ops())
        with torch.no_grad():
            out.append(model(inputs, {k: torch.as_tensor(v) for k, v in hist.items()}).numpy())
    return np.stack(out)


def hard_values(task, root, obs_seq) -> np.ndarray:
    """One interpreter per episode (column), ticked through its states."""
    policies = [TreePolicy(task, root) for _ in range(obs_seq.shape[1])]
    return np.stack([[p.value(obs[i]) for i, p in enumerate(policies)] for obs in obs_seq])


def assert_same(task, soft, hard, ok):
    assert soft.shape == hard.shape
    np.testing.assert_allclose(soft[:, ok], hard[:, ok], rtol=1e-9, atol=1e-9)
    if task.action.discrete:
        assert (task.action.to_env(soft[:, ok]) == task.action.to_env(hard[:, ok])).all()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees(max_depth=4), st.integers(0, 2**32 - 1))
def test_a_tree_as_a_one_path_graph_is_the_tick_interpreter_at_low_temperature(named, seed):
    name, tree = named
    task = program(name).task
    graph = graph_from_tree(tree.root)
    model = SoftGraph(graph, task, temperature=T_HARD, dtype=torch.float64)
    assert model.omega.numel() == 0 and len(graph.sites) == len(leaves(tree.root))
    obs_seq = sequences(np.random.default_rng(seed), task, batch=6, ticks=3)
    conds = [(l.node, l.args, l.params) for l in leaves(tree.root) if l.kind == "condition"]
    ok = np.all([decided(conds, task, obs) for obs in obs_seq], axis=0)
    assert_same(task, soft_values(model, graph, task, obs_seq), hard_values(task, tree.root, obs_seq), ok)


GRAMMARS = {
    "cartpole": """grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant() | linear(x)
}
""",
    "pendulum": """grammar {
    BT   := seq(Cond, BT) | fallback(Cond, seq(Cond, Act), BT) | Act
    Cond := affine(s)
    Act  := constant() | pid(s, goal = [1, 0, 0])
}
synth { depth = 2 }
""",
}


@pytest.mark.parametrize("name", sorted(GRAMMARS))
@pytest.mark.parametrize("depth", [2, 3, 4])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_graph_at_one_hot_omega_is_its_greedy_tree(name, depth, seed):
    prog = load_text(TASKS[name] + GRAMMARS[name], f"{name}.bt")
    task, graph = prog.task, lower(prog.grammar, depth)
    model = SoftGraph(graph, task, temperature=T_HARD, seed=seed, dtype=torch.float64)
    rng = np.random.default_rng(seed)
    with torch.no_grad():
        for p in model.theta.parameters():
            p.copy_(torch.as_tensor(rng.normal(0.0, 1.0, size=p.shape)))
        model.omega.zero_()
        for sl in model.omega_slice.values():  # one production per position gets all the weight
            model.omega[sl.start + int(rng.integers(sl.stop - sl.start))] = 60.0
    root = tree_of(graph, model)
    obs_seq = sequences(rng, task, batch=8, ticks=3)
    conds = [(s.node, s.args, model.site_params(s.index)) for s in graph.sites if s.node.kind == "condition"]
    ok = np.all([decided(conds, task, obs) for obs in obs_seq], axis=0)
    assert_same(task, soft_values(model, graph, task, obs_seq), hard_values(task, root, obs_seq), ok)


def test_a_hand_written_tree_from_text():
    text = (
        TASKS["cartpole"]
        + """tree t {
    fallback {
        seq { affine(x, w = [0.1, 0.5, 10, 2], b = 0)  constant(a = [0, 1]) }
        seq { affine(x, w = [1, 0, 0, 0], b = -0.5) }
    }
}
"""
    )
    prog = load_text(text, "t.bt")
    root = prog.trees[0].root
    graph = graph_from_tree(root)
    model = SoftGraph(graph, prog.task, temperature=T_HARD, dtype=torch.float64)
    obs_seq = sequences(np.random.default_rng(0), prog.task, batch=64, ticks=1)
    conds = [(l.node, l.args, l.params) for l in leaves(root) if l.kind == "condition"]
    ok = decided(conds, prog.task, obs_seq[0])
    soft, hard = soft_values(model, graph, prog.task, obs_seq), hard_values(prog.task, root, obs_seq)
    assert_same(prog.task, soft, hard, ok)
    assert len(set(map(tuple, hard[0]))) == 2  # the action and the default (no action ran) both occur


def test_gradients_reach_omega_theta_and_log_std():
    for name, depth in (("cartpole", 3), ("pendulum", 3)):
        prog = load_text(TASKS[name] + GRAMMARS[name], f"{name}.bt")
        model = SoftGraph(lower(prog.grammar, depth), prog.task, temperature=1.0, dtype=torch.float64)
        rng = np.random.default_rng(0)
        obs = torch.as_tensor(rng.normal(size=(16, *prog.task.obs_shape)))
        graph = model.graph
        features = HistoryFeatures([(s.node, s.args) for s in graph.sites])
        features.step(prog.task.input_values(rng.normal(size=obs.shape)))  # a tick before, so prev(s) − s ≠ 0
        hist = {k: torch.as_tensor(v) for k, v in features.step(prog.task.input_values(obs.numpy())).items()}
        value = model(prog.task.input_values(obs, torch_ops()), hist)
        dist = model.distribution(value)
        action = dist.sample()
        logp = dist.log_prob(action)
        (logp.sum() + value.pow(2).sum()).backward()
        assert model.omega.grad is not None and model.omega.grad.abs().sum() > 0
        for pname, p in model.theta.named_parameters():
            assert p.grad is not None and p.grad.abs().sum() > 0, pname
        if not prog.task.action.discrete:
            assert model.log_std.grad is not None and model.log_std.grad.abs().sum() > 0


@pytest.mark.parametrize("name", ["cartpole", "pendulum"])
def test_log_prob_and_entropy_are_torch_distributions_own_bit_for_bit(name):
    """PPO's loss takes them from log_prob_entropy, not from a distribution object: the
    same values and the same gradients, to the last bit."""
    prog = load_text(TASKS[name] + GRAMMARS[name], f"{name}.bt")
    model = SoftGraph(lower(prog.grammar, 3), prog.task, temperature=1.0)
    with torch.no_grad():
        model.log_std.fill_(-0.3)
    rng = np.random.default_rng(1)
    obs = torch.as_tensor(rng.normal(size=(64, *prog.task.obs_shape)), dtype=torch.get_default_dtype())
    features = HistoryFeatures([(s.node, s.args) for s in model.graph.sites])
    features.step(prog.task.input_values(rng.normal(size=obs.shape)))
    hist = {k: torch.as_tensor(v, dtype=obs.dtype) for k, v in features.step(prog.task.input_values(obs.numpy())).items()}
    grads = []
    for direct in (True, False):
        model.zero_grad()
        value = model(prog.task.input_values(obs, torch_ops()), hist)
        torch.manual_seed(0)
        action = model.distribution(value.detach()).sample()
        if direct:
            logp, entropy = model.log_prob_entropy(value, action)
        else:
            dist = model.distribution(value)
            logp, entropy = dist.log_prob(action), dist.entropy()
            if not prog.task.action.discrete:
                logp, entropy = logp.sum(-1), entropy.sum(-1)
        (logp.mean() - 0.1 * entropy.mean()).backward()
        grads.append((logp.detach(), entropy.detach(), [p.grad.clone() for p in model.parameters() if p.grad is not None]))
    (lp1, e1, g1), (lp2, e2, g2) = grads
    assert torch.equal(lp1, lp2) and torch.equal(e1, e2)
    assert len(g1) == len(g2) > 0 and all(torch.equal(a, b) for a, b in zip(g1, g2))


@pytest.mark.parametrize("name", ["cartpole", "pendulum"])
def test_acting_samples_what_the_distribution_samples_bit_for_bit(name):
    """Rollouts take actions and log-probabilities from SoftGraph.sample, not from a
    distribution object: the same random draws, the same values; with a given noise
    draw (correlated or coloured exploration), the mean plus the std times it."""
    prog = load_text(TASKS[name] + GRAMMARS[name], f"{name}.bt")
    model = SoftGraph(lower(prog.grammar, 3), prog.task, temperature=1.0)
    with torch.no_grad():
        model.log_std.fill_(-0.3)
    obs = torch.as_tensor(np.random.default_rng(2).normal(size=(8, *prog.task.obs_shape)), dtype=torch.get_default_dtype())
    features = HistoryFeatures([(s.node, s.args) for s in model.graph.sites])
    hist = {k: torch.as_tensor(v, dtype=obs.dtype) for k, v in features.step(prog.task.input_values(obs.numpy())).items()}
    with torch.inference_mode():
        value = model(prog.task.input_values(obs, torch_ops()), hist)
        for seed in range(5):
            torch.manual_seed(seed)
            action, logp = model.sample(value)
            torch.manual_seed(seed)
            dist = model.distribution(value)
            expected = dist.sample()
            assert torch.equal(action, expected)
            assert torch.equal(logp, dist.log_prob(expected) if prog.task.action.discrete else dist.log_prob(expected).sum(-1))
        if not prog.task.action.discrete:
            noise = torch.randn(value.shape)
            action, logp = model.sample(value, noise)
            assert torch.equal(action, dist.mean + dist.stddev * noise) and torch.equal(logp, dist.log_prob(action).sum(-1))


PAPER = (
    TASKS["cartpole"]
    + """grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""
)


@pytest.mark.parametrize("d", range(1, 7))
def test_model_sizes_follow_the_closed_form(d):
    """The paper's grammar (CartPole: affine over 4 inputs, constants over 2 actions):
    BT positions 2^d − 1, as many Act, 2^(d−1) − 1 Cond; ω has 3 weights per BT above
    the last level; θ is 2 per constant and 5 per affine condition."""
    prog = load_text(PAPER, "paper.bt")
    graph = lower(prog.grammar, d)
    model = SoftGraph(graph, prog.task)
    bt, cond = 2**d - 1, 2 ** (d - 1) - 1
    assert len(graph.positions) == 2 * bt + cond
    assert len(graph.sites) == bt + cond
    assert model.omega.numel() == 3 * cond == graph.n_arch_params()
    assert sum(p.numel() for p in model.theta.parameters()) == 2 * bt + 5 * cond == graph.n_node_params()
    assert len(model.site_groups) == (2 if d > 1 else 1)  # one stacked group per node call of the grammar
    assert len(model.waves) == d - 1  # one evaluation wave per level that has a choice
    assert sum(len(w) for w in model.waves) == d - 1


def test_state_dict_loads_with_weights_only(tmp_path):
    prog = load_text(PAPER, "paper.bt")
    model = SoftGraph(lower(prog.grammar, 3), prog.task, seed=3)
    torch.save(model.state_dict(), tmp_path / "g.pt")
    other = SoftGraph(lower(prog.grammar, 3), prog.task, seed=4)
    other.load_state_dict(torch.load(tmp_path / "g.pt", weights_only=True))
    for (k, a), (_, b) in zip(model.state_dict().items(), other.state_dict().items()):
        assert torch.equal(a, b), k


def test_site_params_round_trip_into_leaves():
    prog = load_text(PAPER, "paper.bt")
    graph = lower(prog.grammar, 3)
    model = SoftGraph(graph, prog.task, seed=5)
    root = tree_of(graph, model, choose=lambda pos: 0)  # seq(Cond, BT) wherever there is a choice
    for leaf in leaves(root):
        assert isinstance(leaf, Leaf) and set(leaf.params) == {p.name for p in leaf.node.params}


def test_the_architecture_temperature_sharpens_the_choice_and_extraction_reads_it():
    """softmax(ω / τ): τ → 0 makes the mixture the most likely production's outcome, and
    position_logits / choice_probs (what extraction reads) are the tempered ones."""
    prog = load_text(TASKS["cartpole"] + GRAMMARS["cartpole"], "t.bt")
    graph = lower(prog.grammar, 3)
    model = SoftGraph(graph, prog.task, temperature=1.0, seed=0)
    with torch.no_grad():
        model.omega.copy_(torch.linspace(-1.0, 1.0, model.omega.numel(), dtype=model.omega.dtype))
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(64, 4)))
    inputs = prog.task.input_values(obs, torch_ops())
    soft = model(inputs)
    model.arch_temperature.fill_(1e-4)
    sharp = model(inputs)
    probs = model.choice_probs()
    assert all(np.isclose(p.max(), 1.0) for p in probs.values())
    for i, p in probs.items():
        np.testing.assert_allclose(torch.softmax(model.position_logits(i), -1).detach().numpy(), p)
    assert not torch.allclose(soft, sharp)
    assert "arch_temperature" in model.state_dict()


def test_the_search_anneals_both_temperatures_in_its_second_half():
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.pipeline import anneal_fraction, search

    assert anneal_fraction(0.05, 0.0) == anneal_fraction(0.05, 0.5) == 1.0
    assert anneal_fraction(0.05, 0.75) == pytest.approx(0.05**0.5) and anneal_fraction(0.05, 1.0) == pytest.approx(0.05)
    assert anneal_fraction(1.0, 0.9) == 1.0
    prog = load_text(TASKS["cartpole"] + GRAMMARS["cartpole"], "t.bt")
    config = SynthConfig(search=2048, temperature=2.0, search_anneal=0.1, envs=2, rollout=64)
    result = search(lower(prog.grammar, 3), prog.task, config)
    assert len(result.history) == 16
    assert result.model.temperature == pytest.approx(0.2)
    assert float(result.states["final"]["arch_temperature"]) == pytest.approx(0.1)


def test_the_action_temperature_sharpens_discrete_actions_and_keeps_their_argmax():
    """Discrete actions: the policy value is the logits ÷ τ (softmax(logits / τ) is what is
    sampled), so the hard tree's action, their argmax, is the same at every τ; a
    continuous action's mean is not touched (its log-std is what explores)."""
    rng = np.random.default_rng(0)
    for name, obs_dim in (("cartpole", 4), ("pendulum", 3)):
        prog = load_text(TASKS[name] + GRAMMARS[name].replace("pid(s, goal = [1, 0, 0])", "linear(s)"), "t.bt")
        model = SoftGraph(lower(prog.grammar, 2), prog.task, temperature=1.0, seed=0)
        inputs = prog.task.input_values(torch.as_tensor(rng.normal(size=(64, obs_dim))), torch_ops())
        with torch.no_grad():
            plain = model(inputs)
            model.action_temperature = 0.1
            sharp = model(inputs)
        if prog.task.action.discrete:
            torch.testing.assert_close(sharp, plain / 0.1)
            assert (sharp.argmax(-1) == plain.argmax(-1)).all()
        else:
            assert torch.equal(sharp, plain)


def test_the_search_anneals_the_action_temperature_and_fine_tuning_trains_at_its_end(monkeypatch):
    import btc.runtime.train.finetune as finetune_module
    from btc.runtime.evaluate import Score
    from btc.runtime.train.config import SynthConfig
    from btc.runtime.train.pipeline import finetune_tree, search
    from btc.runtime.tree import Tree

    prog = load_text(TASKS["cartpole"] + GRAMMARS["cartpole"], "t.bt")
    config = SynthConfig(search=2048, finetune=1024, action_anneal=0.2, envs=2, rollout=64)
    result = search(lower(prog.grammar, 3), prog.task, config)
    assert result.model.action_temperature == pytest.approx(0.2)
    seen = []

    class Watched(finetune_module.PPOTrainer):
        def collect(self, envs, state):
            seen.append(self.model.action_temperature)
            return super().collect(envs, state)

    monkeypatch.setattr(finetune_module, "PPOTrainer", Watched)
    known = Score(0.0, 0.0, 10, 0.0, None, [0.0] * 10)  # the input tree's selection score, so the budget is all PPO's
    finetune_tree(prog.task, config, Tree(prog.task.name, tree_of(result.graph, result.model)), initial=known)
    assert seen and set(seen) == {0.2}


@pytest.mark.parametrize("outputs, inputs", [(1, 9), (17, 348)])
def test_a_batch_of_matrix_vector_products_is_the_interpreters(outputs, inputs):
    """`W @ x` in a node body over stacked sites and a batch of states: small matrices
    keep matmul's rounding (every recorded figure's), large ones run as one einsum (a
    Humanoid `linear(x)` forward pass 41 ms → 0.65 ms); both compute the interpreter's
    values."""
    from btc.runtime.expr import BinOp, Ref
    from btc.runtime.train.torch_ops import EINSUM_FROM

    rng = np.random.default_rng(0)
    w, x = rng.standard_normal((9, outputs, inputs)), rng.standard_normal((256, 9, inputs))
    expr = BinOp((outputs,), "@", Ref((outputs, inputs), "W", "param"), Ref((inputs,), "x", "input"))
    hard = evaluate(expr, {"W": w, "x": x})
    soft = evaluate(expr, {"W": torch.as_tensor(w), "x": torch.as_tensor(x)}, torch_ops())
    np.testing.assert_allclose(soft.numpy(), hard, rtol=1e-12, atol=1e-12)
    if outputs * inputs < EINSUM_FROM:
        assert torch.equal(soft, torch.matmul(torch.as_tensor(w), torch.as_tensor(x)[..., None])[..., 0])
