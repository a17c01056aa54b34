"""Fine-tuning an extracted tree: starts from the tree's parameters, anneals the gate
temperature, keeps the tree's structure, never returns a tree worse than its input on the
episodes both were judged on, and is deterministic."""

import dataclasses

import numpy as np
import torch
from conftest import EXAMPLES

from btc import compiler
from btc.runtime.evaluate import run_episodes
from btc.runtime.tick import TreePolicy
from btc.runtime.train import finetune as finetune_module
from btc.runtime.train.config import SynthConfig
from btc.runtime.train.finetune import AUTO_EVALUATIONS, AUTO_SHARE, FINALISTS, RESCORE_SHARE, finetune, temperature_at
from btc.runtime.train.ppo import PPOConfig
from btc.runtime.train.soft import SoftGraph, graph_from_tree
from btc.runtime.tree import leaves, structure

HAND = compiler.load(str(EXAMPLES / "cartpole_hand.bt"))


def shape_of(node):
    """A tree's structure without parameter values."""
    s = structure(node)

    def strip(s):
        if s[0] in ("seq", "fallback"):
            return (s[0], tuple(strip(c) for c in s[1]))
        return s[:3]

    return strip(s)


def mistuned():
    root = compiler.load(str(EXAMPLES / "cartpole_hand.bt")).trees[0].root
    cond = leaves(root)[0]
    cond.params = {"w": np.array([0.0, 0.0, 1.0, 0.0]), "b": np.array(0.0)}  # pole angle only
    return root


def test_the_soft_model_starts_from_the_tree_parameters():
    root = mistuned()
    model = SoftGraph(graph_from_tree(root), HAND.task)
    for i, leaf in enumerate(leaves(root)):
        for name, value in leaf.params.items():
            np.testing.assert_array_equal(model.site_params(i)[name], value)


def test_temperature_anneals_geometrically():
    assert temperature_at(0.0, 1.0, 0.01) == 1.0
    assert abs(temperature_at(0.5, 1.0, 0.01) - 0.1) < 1e-12
    assert abs(temperature_at(1.0, 1.0, 0.01) - 0.01) < 1e-12


def never_worse(result) -> bool:
    """The chosen tree beat the input on the selection episodes, or the input was a
    finalist and the chosen one beat it over both sets of episodes."""
    n = result.initial.episodes
    if np.mean(result.score.returns[:n]) >= result.initial.mean:
        return True
    again = [f for f in result.finalists if f.returns[:n] == result.initial.returns]
    return bool(again) and result.score.mean >= again[0].mean


def rescored_steps(result) -> int:
    """The steps of the finalists' fresh episodes (the second half of each one's score)."""
    return sum(sum(f.lengths[result.initial.episodes :]) for f in result.finalists)


def test_finetune_keeps_the_structure_never_worsens_and_is_deterministic():
    config = PPOConfig.of(SynthConfig(envs=4, rollout=64, seed=3), steps=3 * 4 * 64)
    runs = [finetune(HAND.task, mistuned(), config, evaluations=3, eval_episodes=1) for _ in range(2)]  # every update scored
    first, second = runs
    assert shape_of(first.root) == shape_of(HAND.trees[0].root)
    assert never_worse(first)
    # the selection episodes count, and PPO stops where the next update and evaluation would
    # pass the budget; PPO counts valid transitions only (a NEXT_STEP autoreset step is not one)
    assert 0 < first.selection_steps < first.env_steps <= 3 * 4 * 64 and not first.interrupted
    assert (
        first.env_steps == first.history[-1]["step"] + rescored_steps(first)
        and first.env_steps - first.selection_steps <= len(first.history) * 4 * 64
    )
    assert 1 <= len(first.history) < 3
    temps = [row["temperature"] for row in first.history]
    assert temps[0] == 1.0 and all(a > b for a, b in zip(temps, temps[1:]))
    assert all(row["hard_mean"] is not None for row in first.history)
    assert structure(first.root) == structure(second.root)
    assert [r["hard_mean"] for r in first.history] == [r["hard_mean"] for r in second.history]


def test_evaluations_set_how_often_the_hard_tree_is_scored():
    """``evaluations`` (the ``finetune_evals`` setting) spreads that many hard-tree scores
    over the run, plus the last update's."""
    config = PPOConfig.of(SynthConfig(envs=2, rollout=16, seed=0, epochs=1), steps=16 * 2 * 16)
    scored = {}
    for evaluations in (2, 8):
        root = mistuned()
        leaves(root)[0].params["b"] = np.array(-100.0)  # always pushes left: 1-episode evaluations are short
        result = finetune(HAND.task, root, config, evaluations=evaluations, eval_episodes=1)
        scored[evaluations] = sum(row["hard_mean"] is not None for row in result.history)
    assert 2 <= scored[2] <= 3 and scored[8] >= 2 * scored[2]  # the budget, selection episodes included, cuts the last few


def test_automatic_evaluations_adapt_to_what_an_evaluation_costs(monkeypatch):
    """``evaluations = 0`` scores the hard tree at each tenth of the run where the
    selection episodes stay within a fifth of the steps so far, and at the end: every
    checkpoint where episodes are short, one or two where they take much of the budget.
    (The final re-scoring, which holds steps back, is off here: that is the next test's.)"""
    monkeypatch.setattr(finetune_module, "RESCORE_SHARE", 0.0)
    config = PPOConfig.of(SynthConfig(envs=2, rollout=16, seed=0, epochs=1), steps=40 * 2 * 16)
    cheap = mistuned()
    leaves(cheap)[0].params["b"] = np.array(-100.0)  # always pushes left: about 10 steps an episode
    short = finetune(HAND.task, cheap, config, eval_episodes=1)
    assert sum(row["hard_mean"] is not None for row in short.history) == AUTO_EVALUATIONS
    config = dataclasses.replace(config, steps=4 * config.steps)
    balanced = finetune(HAND.task, HAND.trees[0].root, config, eval_episodes=1)  # 500 steps an episode
    assert 1 <= [row["hard_mean"] is not None for row in balanced.history].count(True) <= 2
    assert balanced.selection_steps <= AUTO_SHARE * balanced.env_steps
    fixed = finetune(HAND.task, HAND.trees[0].root, config, evaluations=4, eval_episodes=1)
    assert len(balanced.history) > len(fixed.history)  # PPO kept updates that fixed evaluations take


def test_the_best_trees_within_their_noise_are_scored_again_on_fresh_episodes():
    """Of candidates within their noise of each other the best on the selection episodes
    is the likeliest lucky one: the finalists are scored again on as many fresh episodes
    and the best over both sets is kept, within the budget, and the same way every run."""
    config = PPOConfig.of(SynthConfig(envs=2, rollout=16, seed=0, epochs=1), steps=40 * 2 * 16)
    root = mistuned()
    leaves(root)[0].params["b"] = np.array(-100.0)  # always pushes left: about 10 steps an episode
    runs = [finetune(HAND.task, root, config, eval_episodes=5) for _ in range(2)]
    result = runs[0]
    assert 2 <= len(result.finalists) <= FINALISTS and all(f.episodes == 10 for f in result.finalists)
    assert result.score is max(result.finalists, key=lambda f: f.mean)
    assert result.env_steps <= config.steps
    assert result.env_steps - result.history[-1]["step"] == sum(
        sum(f.lengths[5:]) for f in result.finalists
    )  # counted after the last update
    fresh = result.score.returns[5:]
    assert fresh == run_episodes(TreePolicy(HAND.task, result.root), HAND.task, episodes=5, seed=1_000_000 + 100_000).returns
    assert structure(result.root) == structure(runs[1].root) and result.score.returns == runs[1].score.returns


def test_no_re_scoring_where_it_would_take_much_of_the_budget():
    """The hand tree balances for 500 steps an episode: scoring finalists again would take
    more than RESCORE_SHARE of this budget, so the selection episodes decide."""
    config = PPOConfig.of(SynthConfig(envs=4, rollout=64, seed=3), steps=6_000)
    result = finetune(HAND.task, HAND.trees[0].root, config, eval_episodes=2)
    assert result.finalists == [] and result.score.episodes == 2 and 2 * 2 * 500 > RESCORE_SHARE * 6_000


def test_a_step_limit_drops_the_episode_it_cuts_short():
    policy = TreePolicy(HAND.task, mistuned())
    full = run_episodes(policy, HAND.task, episodes=10, seed=1_000_000)
    limit = sum(full.lengths[:3]) + 5  # inside the fourth episode
    cut = run_episodes(policy, HAND.task, episodes=10, seed=1_000_000, max_steps=limit)
    assert cut.returns == full.returns[:3] and cut.episodes == 3
    assert cut.cut_steps == 5 and cut.steps == limit
    assert run_episodes(policy, HAND.task, episodes=10, seed=1_000_000, max_steps=10_000).returns == full.returns


def test_a_budget_that_ends_inside_the_input_trees_evaluation_returns_it_untrained():
    """The hand tree balances for 500 steps an episode: a 1,200-step budget ends inside its
    third selection episode.  Fine-tuning takes exactly the budget and trains nothing."""
    root = HAND.trees[0].root
    config = PPOConfig.of(SynthConfig(envs=4, rollout=64, seed=3), steps=1_200)
    result = finetune(HAND.task, root, config, eval_episodes=10)
    assert result.root is root and result.history == []
    assert result.env_steps == result.selection_steps == 1_200
    assert result.initial.episodes == 2 and result.initial.mean == 500.0


def test_fine_tuning_never_passes_its_budget():
    for budget in (300, 700, 1_000, 1_500, 2_600):
        config = PPOConfig.of(SynthConfig(envs=4, rollout=64, seed=3), steps=budget)
        result = finetune(HAND.task, mistuned(), config, evaluations=3, eval_episodes=10)
        assert result.env_steps <= budget, (budget, result.env_steps)
        assert all(row["step"] <= budget for row in result.history)


def test_fine_tunings_note_says_it_was_stopped_where_it_kept_the_extracted_tree():
    """Found by a probe: stopped after some updates with the extracted tree still best, the
    stage line said only "kept the extracted tree: no evaluation beat it"."""
    from btc.runtime.train.finetune import FinetuneResult
    from btc.runtime.train.pipeline import finetune_note

    tree = compiler.load(EXAMPLES / "cartpole_hand.bt").trees[0]
    stopped = FinetuneResult(tree.root, None, None, 0, history=[{}, {}], interrupted=True)
    assert finetune_note(stopped, tree) == "interrupted after 2 updates; kept the extracted tree: no evaluation beat it"
    ran = dataclasses.replace(stopped, interrupted=False)
    assert finetune_note(ran, tree) == "kept the extracted tree: no evaluation beat it"


PENDULUM = """
task p {
    env     = gym("Pendulum-v1")
    input x = obs
}
tree p {
    constant(a = [0.5])
}
"""


def test_fine_tuning_starts_from_the_exploration_noise_it_is_given():
    """The pipeline hands fine-tuning the search's learned log-std: its tree acts as the
    search's policy did, and PPO explores as the search ended exploring (restarting at the
    initial noise, std 1, let an InvertedDoublePendulum tree that balances fall within
    steps in every fine-tuning rollout)."""
    program = compiler.load_text(PENDULUM, "p.bt")
    config = PPOConfig.of(SynthConfig(envs=2, rollout=64, seed=0), steps=1000)  # an evaluation (200 steps) and updates
    gaussian = 0.5 + 0.5 * np.log(2 * np.pi)  # a one-dimensional Gaussian's entropy less its log-std

    def first_entropy(**given):
        result = finetune(program.task, program.trees[0].root, config, evaluations=1, eval_episodes=1, **given)
        return result.history[0]["entropy"] - gaussian  # the log-std PPO's first update started near

    assert abs(first_entropy()) < 0.05  # config.log_std = 0
    assert abs(first_entropy(log_std=torch.tensor([-1.5])) + 1.5) < 0.05


def test_fine_tuning_takes_the_searchs_noise_where_the_tree_beats_the_searchs_policy():
    from btc.runtime.train.pipeline import Extraction, SearchResult, finetune_noise

    program = compiler.load_text(PENDULUM, "p.bt")
    tree = program.trees[0]
    model = SoftGraph(graph_from_tree(tree.root), program.task, log_std=-1.25)
    result = SearchResult(model.graph, model)
    score = run_episodes(TreePolicy(program.task, tree.root), program.task, episodes=4)
    extraction = Extraction(tree, score)
    error = score.std / 2  # the mean's standard error over 4 episodes
    assert error > 0
    searched = finetune_noise(result, extraction, soft=score.mean - 2.5 * error)  # the tree is ahead: the search's noise
    assert searched is not None and torch.equal(searched, torch.tensor([-1.25], dtype=searched.dtype))
    assert finetune_noise(result, extraction, soft=score.mean - 1.5 * error) is None  # ahead within its noise: afresh
    assert finetune_noise(result, extraction, soft=score.mean + 1) is None  # behind: afresh, from log_std
    assert finetune_noise(result, Extraction(tree), soft=score.mean - 1) is None  # not scored
    assert finetune_noise(result, extraction, soft=None) is None  # no training episode ended


def test_fine_tuning_steps_the_log_std_at_the_searchs_fraction_of_thetas_rate():
    from btc.runtime.train.pipeline import finetune_log_std_lr

    assert finetune_log_std_lr(SynthConfig()) == SynthConfig().log_std_lr  # both stages at θ's 0.01: as given
    # Pendulum's block: θ at 0.03 in the search, 0.01 in fine-tuning; the log-std at θ's rate in each, as before it had its own
    assert finetune_log_std_lr(SynthConfig(lr=0.03, log_std_lr=0.03)) == 0.01
    assert finetune_log_std_lr(SynthConfig(lr=0.02, log_std_lr=0.002, finetune_lr=0.01)) == 0.001
