"""Polishing a tree with the cross-entropy method: parameters in and out of the flat
vector, steps scaled by each parameter's effect on its node's output, the budget kept,
never worse than the input on the validation episodes, deterministic, and able to find
MountainCar's goal from a tree that never reaches it."""

import numpy as np
from conftest import EXAMPLES

from btc import compiler
from btc.runtime.evaluate import run_episodes
from btc.runtime.tick import TreePolicy
from btc.runtime.train.polish import parameter_scales, parameter_slots, polish, visited_samples, with_parameters
from btc.runtime.tree import leaves, structure

MOUNTAINCAR = """
task mountaincar {
    env     = gym("MountainCar-v0")
    input x = obs as [position, velocity]
    actions = [push_left, no_push, push_right]
    default = no_push
    success = terminated
}
tree mountaincar {
    fallback {
        seq {
            affine(x, w = [0.01, -0.02], b = -0.1)
            constant(a = [0, 0, 1])
        }
        constant(a = [1, 0, 0])
    }
}
"""


def mountaincar(tmp_path):
    path = tmp_path / "mc.bt"
    path.write_text(MOUNTAINCAR)
    return compiler.load(str(path))


def test_parameters_go_into_the_flat_vector_and_back_in_tick_order():
    program = compiler.load(str(EXAMPLES / "cartpole_hand.bt"))
    root = program.trees[0].root
    slots, vector = parameter_slots(root)
    assert [(s.leaf, s.name, s.shape) for s in slots] == [(0, "w", (4,)), (0, "b", ()), (1, "a", (2,)), (2, "a", (2,))]
    assert vector.tolist() == [0.1, 0.5, 10, 2, 0, 0, 1, 1, 0]
    assert structure(with_parameters(root, slots, vector)) == structure(root)
    moved = with_parameters(root, slots, vector + 1)
    assert leaves(moved)[0].params["w"].tolist() == [1.1, 1.5, 11, 3] and leaves(root)[0].params["w"][0] == 0.1


def test_steps_are_scaled_by_each_parameters_effect_on_the_output(tmp_path):
    program = mountaincar(tmp_path)
    root = program.trees[0].root
    slots, vector = parameter_slots(root)
    samples, steps = visited_samples(program.task, root, 1, seed=0)
    assert steps == 200 and all(len(s) == 200 for s in samples)
    scales = parameter_scales(program.task, root, slots, vector, samples)
    x = np.stack([a["x"] for a, _ in samples[0]])
    rms = np.sqrt(np.mean(x**2, axis=0))
    w_pos, w_vel, b = scales[:3]
    # affine: d(score)/dw_i = x_i, d(score)/db = 1, so the scales go as 1/RMS(x_i)
    assert np.isclose(w_vel / w_pos, rms[0] / rms[1], rtol=1e-3) and np.isclose(w_pos * rms[0], b, rtol=1e-3)
    assert w_vel / w_pos > 10  # the velocity is two orders of magnitude smaller than the position


def test_polish_keeps_the_budget_never_worsens_and_is_deterministic(tmp_path):
    program = mountaincar(tmp_path)
    root = program.trees[0].root
    runs = [polish(program.task, root, 30_000, population=8, episodes=2, seed=1) for _ in range(2)]
    first, second = runs
    assert first.env_steps <= 30_000 and len(first.history) >= 2 and not first.interrupted
    assert first.score.mean >= first.initial.mean == -200.0
    assert structure(first.root) == structure(second.root)
    assert [{**r, "seconds": 0} for r in first.history] == [{**r, "seconds": 0} for r in second.history]
    steps = [row["step"] for row in first.history]
    assert steps == sorted(steps) and steps[-1] < first.env_steps  # the validation episodes come last
    for row in first.history:  # every candidate's episodes, as PPO's rows list the episodes that ended
        assert len(row["finished"]) == 8 * 2 and np.isclose(np.mean(row["finished"]), row["mean_return"])


def test_polish_finds_the_goal_from_a_tree_that_never_reaches_it(tmp_path):
    program = mountaincar(tmp_path)
    root = program.trees[0].root
    assert run_episodes(TreePolicy(program.task, root), program.task, episodes=20).mean == -200.0
    result = polish(program.task, root, 60_000, seed=0)
    score = run_episodes(TreePolicy(program.task, result.root), program.task, episodes=100)
    assert score.success_rate > 0.5 and score.mean > -170


def test_a_budget_too_small_for_one_generation_returns_the_input_tree(tmp_path):
    program = mountaincar(tmp_path)
    root = program.trees[0].root
    result = polish(program.task, root, 1_000)
    assert result.root is root and result.score is None and result.history == [] and result.env_steps == 200
    for steps in (0, 1, 50):  # less than the probe episode: it stops at the budget (it spent 200)
        result = polish(program.task, root, steps)
        assert result.root is root and result.score is None and result.env_steps == steps


ACROBOT = """
task acrobot {
    env     = gym("Acrobot-v1")
    input x = obs as [cos_a, sin_a, cos_b, sin_b, vel_a, vel_b]
    actions = [torque_neg, torque_none, torque_pos]
    default = torque_none
    success = terminated
}
tree acrobot {
    fallback {
        affine(x, w = [-2.256392002105713, 0.5311353802680969, -2.4788713455200195, 2.1485297679901123, 0.3281600773334503, -0.23475541174411774], b = -1.760831356048584)
        seq {
            affine(x, w = [1.4125322103500366, -0.5661646127700806, 0.17194461822509766, 2.274231195449829, 0.690253734588623, -2.799395799636841], b = 0.24018746614456177)
            constant(a = [3.049699544906616, -1.096165657043457, -1.8052128553390503])
        }
        constant(a = [-5.724189281463623, -1.7373815774917603, 4.898331165313721])
    }
}
"""


def test_the_budget_holds_when_the_candidates_run_longer_than_the_input(tmp_path):
    """A synthesized Acrobot tree swings up in about 90 steps; many of its perturbations
    never do and run the full 500.  Estimating a generation's cost from the input's
    episodes once spent 23,983 steps of a 15,000-step budget: polishing now stops inside a
    generation rather than pass its budget."""
    path = tmp_path / "acrobot.bt"
    path.write_text(ACROBOT)
    program = compiler.load(str(path))
    for budget in (7_500, 15_000):
        result = polish(program.task, program.trees[0].root, budget)
        assert result.env_steps <= budget, (budget, result.env_steps)


def test_ctrl_c_ends_the_generations_and_still_picks_the_best_tree(tmp_path, monkeypatch):
    import btc.runtime.train.polish as polish_module

    program = mountaincar(tmp_path)
    root = program.trees[0].root
    calls = []
    real = polish_module.run_population

    def interrupted_once(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:  # the third generation (its candidates run side by side)
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(polish_module, "run_population", interrupted_once)
    result = polish(program.task, root, 100_000, population=4, episodes=1)
    assert result.interrupted and len(result.history) == 2
    assert result.score is not None and result.score.mean >= result.initial.mean  # validated as usual
