"""Distillation (runtime/train/distill.py): an extracted tree's parameters fitted to the
search's soft policy on the states of its last rollouts.  A mistuned tree comes to act as
the policy it imitates, a tree that already does is returned as
it is, history features are replayed as acting computed them, the trainer keeps its last
rollouts and a resumed trainer has the same ones, and synthesis says what the fit did.
Budget: about 20 s."""

import dataclasses
import io

import numpy as np
import pytest
import torch
from conftest import EXAMPLES
from export_support import HAND as HAND_TREES
from test_ppo import PENDULUM, trainer

import btc
from btc.runtime.tick import TreePolicy
from btc.runtime.train.distill import ROUND_STEPS, distill
from btc.runtime.train.ppo import PPOTrainer, Rollouts, make_envs
from btc.runtime.train.soft import SoftGraph, graph_from_tree
from btc.runtime.tree import leaves


def rollouts_of(task, model: SoftGraph, config, updates: int = 2) -> Rollouts:
    """``updates`` rollouts of ``model`` acting (sampling) in ``task``, nothing trained."""
    temperature = model.temperature
    tr = PPOTrainer(model.graph, task, config, model=model)
    model.temperature = temperature  # the trainer sets the configuration's
    envs = make_envs(task, config.envs)
    state = tr.start(envs)
    parts = []
    for _ in range(updates):
        buf = tr.collect(envs, state)
        parts.append(Rollouts(buf.obs, buf.first, buf.valid, buf.hist))
    envs.close()
    return Rollouts.joined(parts)


def acting(envs: int, rollout: int):
    """A PPO configuration to act with: ``envs`` environments, ``rollout`` steps each."""
    return trainer(PENDULUM, envs=envs, rollout=rollout)[1].cfg


def hard_actions(task, root, obs: np.ndarray) -> np.ndarray:
    policy = TreePolicy(task, root)
    return np.array([policy.act(o) for o in obs])


PENDULUM_LINEAR = """task pendulum {
    env     = gym("Pendulum-v1")
    input s = obs as [cos_theta, sin_theta, theta_dot]
}
tree linear_near_the_top {
    fallback {
        seq {
            affine(s, w = [1, 0, 0], b = -0.6)
            linear(s, W = [[-2, -12, -1.5]], b = [0.5])
        }
        constant(a = [1.5])
    }
}
"""


def test_a_continuous_action_is_fitted_within_the_action_box():
    teacher_program = btc.loads(PENDULUM_LINEAR)
    task = teacher_program.task
    teacher = SoftGraph(graph_from_tree(teacher_program.trees[0].root), task, 0.01)
    data = rollouts_of(task, teacher, acting(4, 200))
    program = btc.loads(PENDULUM_LINEAR.replace("W = [[-2, -12, -1.5]], b = [0.5]", "W = [[0, 0, 0]], b = [0]").replace("[1.5]", "[0]"))
    fit = distill(task, program.trees[0], teacher, data, 1.0, 0.01, seed=0)
    assert fit.loss_after < 1e-3 * fit.loss_before and fit.fit == "its actions"
    obs = data.obs.reshape(-1, 3)[data.valid.reshape(-1) > 0]
    # the actions as the environment gets them (clipped to ±2): the teacher's
    ours = np.clip(hard_actions(task, fit.tree.root, obs), -2, 2)
    theirs = np.clip(hard_actions(task, teacher_program.trees[0].root, obs), -2, 2)
    assert np.abs(ours - theirs).max() < 0.05


def test_the_tree_is_fitted_again_on_the_states_it_reaches_itself():
    """Rounds of its own acting, as many as the steps pay for (none where they pay for
    less than one), each counted; the states it reached are labelled by the teacher and
    the tree fitted on them too, so it acts as the teacher there."""
    teacher_program = btc.loads(PENDULUM_LINEAR)
    task = teacher_program.task
    teacher = SoftGraph(graph_from_tree(teacher_program.trees[0].root), task, 0.01)
    data = rollouts_of(task, teacher, acting(4, 200))
    program = btc.loads(PENDULUM_LINEAR.replace("W = [[-2, -12, -1.5]], b = [0.5]", "W = [[0, 0, 0]], b = [0]").replace("[1.5]", "[0]"))
    none = distill(task, program.trees[0], teacher, data, 1.0, 0.01, seed=0, student_steps=ROUND_STEPS - 1, max_rounds=4)
    assert none.rounds == none.env_steps == 0
    off = distill(task, program.trees[0], teacher, data, 1.0, 0.01, seed=0, student_steps=10 * ROUND_STEPS, max_rounds=0)
    assert off.rounds == off.env_steps == 0
    fit = distill(task, program.trees[0], teacher, data, 1.0, 0.01, seed=0, student_steps=10 * ROUND_STEPS, max_rounds=4)
    assert 1 <= fit.rounds <= 4 and fit.env_steps == fit.rounds * ROUND_STEPS
    assert f"{fit.env_steps:,} of its own in {fit.rounds} round" in fit.note()
    again = distill(task, program.trees[0], teacher, data, 1.0, 0.01, seed=0, student_steps=10 * ROUND_STEPS, max_rounds=4)
    same = [np.array_equal(a.params[k], b.params[k]) for a, b in zip(leaves(again.tree.root), leaves(fit.tree.root)) for k in a.params]
    assert all(same)  # the same tree: its episodes are seeded
    own = np.stack([o for o in _visited(task, fit.tree.root, 400)])
    ours = np.clip(hard_actions(task, fit.tree.root, own), -2, 2)
    theirs = np.clip(hard_actions(task, teacher_program.trees[0].root, own), -2, 2)
    assert np.abs(ours - theirs).max() < 0.05


def _visited(task, root, steps: int) -> list:
    policy, env = TreePolicy(task, root), task.make_env()
    obs, _ = env.reset(seed=5)
    seen = []
    for _ in range(steps):
        seen.append(obs)
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        if terminated or truncated:
            obs, _ = env.reset(seed=6 + len(seen))
            policy.reset()
    env.close()
    return seen


def test_a_pid_is_fitted_with_its_integral_and_previous_value():
    program = btc.loads(HAND_TREES["pendulum_pid"].replace("kp = [[-2, -12, -1.5]]", "kp = [[0, 0, 0]]"))
    teacher_program = btc.loads(HAND_TREES["pendulum_pid"])
    teacher = SoftGraph(graph_from_tree(teacher_program.trees[0].root), program.task, 0.01)
    fit = distill(program.task, program.trees[0], teacher, rollouts_of(program.task, teacher, acting(4, 200)), 1.0, 0.01, seed=0)
    assert fit.loss_after < 0.01 * fit.loss_before
    kp = next(leaf for leaf in leaves(fit.tree.root) if leaf.node.name == "pid").params["kp"]
    assert np.abs(kp - [[-2, -12, -1.5]]).max() < 0.5 * 12


@pytest.mark.parametrize("program", ["pendulum_pid", "pendulum_every"])
def test_a_tree_that_already_acts_as_the_policy_is_kept_as_it_is(program):
    """The teacher is the tree itself at the last temperature: the loss is zero from the
    start (so the student's history features, replayed, are the ones acting computed: a
    PID's integral and previous value, pendulum_pid; the nodes of pendulum_every) and the
    input tree comes back, the very object."""
    prog = btc.loads(HAND_TREES[program])
    task, root = prog.task, prog.trees[0].root
    teacher = SoftGraph(graph_from_tree(root), task, 0.01)
    data = rollouts_of(task, teacher, acting(3, 150))
    assert data.hist  # the nodes read history
    fit = distill(task, prog.trees[0], teacher, data, 1.0, 0.01, seed=0)
    assert fit.loss_before == 0.0 and fit.tree is prog.trees[0]
    assert "came no nearer" in fit.note()


def test_the_trainer_keeps_its_last_rollouts_and_a_resumed_one_the_same():
    def make():
        _, tr = trainer(PENDULUM, envs=2, rollout=100, steps=1200)
        tr.cfg = dataclasses.replace(tr.cfg, keep_states=350)
        return tr

    first = make()
    saved = None
    for update in first.run():
        if update.update == 3:
            buffer = io.BytesIO()
            torch.save(first.state_dict(), buffer)  # as a checkpoint holds it
            saved = buffer.getvalue()
    kept = first.rollouts()
    assert kept is not None and 350 <= kept.states < 350 + 200  # whole rollouts, the oldest dropped
    assert len(first.recent) == 2
    second = make()
    for _ in second.run(resume=torch.load(io.BytesIO(saved), weights_only=True)):
        pass
    again = second.rollouts()
    np.testing.assert_array_equal(again.obs, kept.obs)
    np.testing.assert_array_equal(again.first, kept.first)
    assert again.hist.keys() == kept.hist.keys()
    assert all(np.array_equal(again.hist[k], kept.hist[k]) for k in kept.hist)


def test_synthesis_says_what_distillation_did():
    result = btc.synthesize(EXAMPLES / "pendulum.bt", depth=2, search=8192, finetune=12_000, polish=0, eval_episodes=5, distill=1)
    extract = next(s for s in result.run.stages if s.stage == "extract")
    fit = result.run.extraction.distilled
    assert "distilled to the search's policy on" in extract.line() and fit.states >= 8192 - 256
    # a fifth of fine-tuning's budget pays for one round of the tree's own states, counted
    assert fit.rounds == 1 and fit.env_steps == ROUND_STEPS and f"{ROUND_STEPS:,} of its own in 1 round" in extract.line()
    assert result.run.extraction.env_steps == ROUND_STEPS + sum(score.steps for score in fit.scores)  # both trees scored
    # both trees scored on the same selection episodes, the better kept (a tie: as extracted)
    assert len(fit.scores) == 2 and fit.scores[0].episodes == fit.scores[1].episodes == 10
    kept = result.run.extracted.root
    assert (kept is fit.tree.root) == (fit.scores[1].mean > fit.scores[0].mean)
    assert f"kept {'distilled' if fit.kept else 'as extracted'}" in extract.line()


def test_a_discrete_task_is_not_distilled():
    """Its soft policy is a distribution over actions, which no argmax matches."""
    result = btc.synthesize(EXAMPLES / "cartpole.bt", search=2048, finetune=1024, eval_episodes=5, distill=1)
    assert result.run.extraction.distilled is None
    assert result.run.search.rollouts is None  # nor does its search keep the states for it
