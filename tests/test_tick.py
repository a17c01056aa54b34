"""The tick interpreter's semantics (paper, appendix A) on hand-built trees."""

import numpy as np
import pytest

from btc.compiler import load_text
from btc.runtime.tick import Tick, TreePolicy, tick
from btc.runtime.tree import Fallback, Sequence, Status

S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING

CARTPOLE = """
task t {
    env     = gym("CartPole-v1")
    input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]
    actions = [left, right]
    default = right
}
"""


class Probe:
    """An extension node that returns a fixed status and counts its ticks."""

    def __init__(self, status):
        self.status, self.ticks = status, 0

    def tick(self, t):
        self.ticks += 1
        return self.status


def run(root):
    t = Tick({}, {}, {})
    return tick(root, t), t


@pytest.mark.parametrize(
    "statuses, expected, ticked",
    [
        ([S, S, S], S, [1, 1, 1]),
        ([S, F, S], F, [1, 1, 0]),
        ([S, R, S], R, [1, 1, 0]),
        ([F, S], F, [1, 0]),
    ],
)
def test_sequence(statuses, expected, ticked):
    probes = [Probe(s) for s in statuses]
    status, _ = run(Sequence(probes))
    assert status is expected
    assert [p.ticks for p in probes] == ticked


@pytest.mark.parametrize(
    "statuses, expected, ticked",
    [
        ([F, F, F], F, [1, 1, 1]),
        ([F, S, F], S, [1, 1, 0]),
        ([F, R, S], R, [1, 1, 0]),
        ([S, F], S, [1, 0]),
    ],
)
def test_fallback(statuses, expected, ticked):
    probes = [Probe(s) for s in statuses]
    status, _ = run(Fallback(probes))
    assert status is expected
    assert [p.ticks for p in probes] == ticked


def policy(tree_text, task=CARTPOLE):
    program = load_text(task + tree_text)
    return TreePolicy(program.task, program.trees[0].root)


def test_condition_threshold_is_inclusive():
    p = policy("""
    tree t { fallback { seq { affine(x, w = [1, 0, 0, 0], b = 0) constant(a = [0, 1]) } constant(a = [1, 0]) } }
    """)
    assert p.act(np.array([0.0, 0, 0, 0])) == 1  # score 0 >= 0: success
    assert p.act(np.array([-1e-9, 0, 0, 0])) == 0
    assert p.act(np.array([2.0, 0, 0, 0])) == 1


def test_tick_without_action_yields_declared_default():
    p = policy("tree t { seq { affine(x, w = [1, 0, 0, 0], b = 0) constant(a = [1, 0]) } }")
    assert p.act(np.array([-1.0, 0, 0, 0])) == 1  # the condition fails: no action ran
    assert p.last_status is F
    assert p.act(np.array([1.0, 0, 0, 0])) == 0


def test_continuous_default_is_zero_clipped():
    task = 'task p { env = gym("MountainCarContinuous-v0")\n input x = obs }'
    p = policy("tree t { seq { affine(x, w = [1, 0], b = -10) constant(a = 0.5) } }", task)
    assert np.array_equal(p.act(np.array([0.0, 0.0])), np.array([0.0], dtype=np.float32))


def test_first_action_of_a_tick_wins():
    p = policy("tree t { seq { constant(a = [0, 1]) constant(a = [1, 0]) } }")
    assert p.act(np.zeros(4)) == 1
    assert p.last_status is S


def test_continuous_action_is_clipped_to_bounds():
    task = 'task p { env = gym("Pendulum-v1")\n input s = obs }'
    p = policy("tree t { constant(a = 7.5) }", task)
    assert p.act(np.zeros(3)).tolist() == [2.0]


HISTORY = """
task p { env = gym("Pendulum-v1")
    input s = obs }
action total(v: vec) { return integral(v[0]) }
action last(v: vec) { return prev(v[0]) }
"""


def test_integral_includes_current_tick_and_resets_per_episode():
    p = policy("tree t { total(s) }", HISTORY)
    p.reset()
    values = [p.value(np.array([x, 0, 0]))[0] for x in (1.0, 2.0, 3.0)]
    assert values == [1.0, 3.0, 6.0]
    p.reset()
    assert p.value(np.array([5.0, 0, 0]))[0] == 5.0


def test_prev_is_last_ticks_value_and_current_at_start():
    p = policy("tree t { last(s) }", HISTORY)
    p.reset()
    values = [p.value(np.array([x, 0, 0]))[0] for x in (1.0, 2.0, 3.0)]
    assert values == [1.0, 1.0, 2.0]
    p.reset()
    assert p.value(np.array([9.0, 0, 0]))[0] == 9.0


def test_history_advances_even_when_its_node_does_not_run():
    tree = "tree t { fallback { seq { affine(s, w = [1, 0, 0], b = 0) total(s) } constant(a = 0) } }"
    p = policy(tree, HISTORY)
    p.reset()
    assert p.value(np.array([-1.0, 0, 0]))[0] == 0.0  # condition fails: constant runs
    assert p.value(np.array([-2.0, 0, 0]))[0] == 0.0
    assert p.value(np.array([4.0, 0, 0]))[0] == 1.0  # integral saw -1, -2, 4


def test_pid_matches_its_formula_over_an_episode():
    task = 'task p { env = gym("Pendulum-v1")\n input s = obs }'
    p = policy("tree t { pid(s, [1, 0, 0], kp = [[1, 2, 3]], ki = [[0.5, 0, 0]], kd = [[0, 0, 2]]) }", task)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(5, 3))
    goal = np.array([1.0, 0, 0])
    p.reset()
    integral = np.zeros(3)
    for k, s in enumerate(states):
        integral += goal - s
        prev = states[k - 1] if k else s
        expected = np.dot([1, 2, 3], goal - s) + 0.5 * integral[0] + 2 * (prev - s)[2]
        assert p.value(s)[0] == pytest.approx(expected, rel=1e-12)
