"""The tick interpreter's semantics (paper, appendix A) on hand-built trees."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import program, trees

from btc.compiler import load_text
from btc.runtime.batch import run_batch
from btc.runtime.evaluate import run_episodes
from btc.runtime.tick import BatchPolicy, Tick, TreePolicy, batchable, tick
from btc.runtime.train.prune import CountingPolicy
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


# ---- the batched interpreter: many episodes at once, each row exactly the one-row tick ----


@settings(max_examples=150, deadline=None)
@given(trees(), st.integers(0, 2**31 - 1))
def test_batched_tick_gives_each_row_the_one_row_value(case, seed):
    """Random trees (pid's history included) on random observations, rows starting
    their episodes at different ticks: every row's action equals the one-row policy's on
    the same observations, bit for bit."""
    name, tree = case
    task = program(name).task
    rng = np.random.default_rng(seed)
    batch, ticks = 5, 6
    obs = rng.normal(0.0, 2.0, (ticks, batch, *task.obs_shape))
    starts = rng.integers(0, ticks, batch)  # row r's episode starts at tick starts[r]
    batched = BatchPolicy(task, tree.root, batch)
    single = [TreePolicy(task, tree.root) for _ in range(batch)]
    assert batchable(task, tree.root)
    for k in range(ticks):
        fresh = np.flatnonzero(starts == k)
        if k == 0 or len(fresh):
            batched.reset(np.arange(batch) if k == 0 else fresh)
        for r in fresh if k else range(batch):
            single[r].reset()
        rows = np.flatnonzero(starts <= k)
        if not len(rows):
            continue
        got = batched.act(obs[k], rows)
        for r, action in zip(rows, got):
            want = single[r].act(obs[k, r])
            assert np.array_equal(np.asarray(action), np.asarray(want)), (k, r)


def test_batched_episodes_score_exactly_as_one_at_a_time():
    text = (
        CARTPOLE
        + """
tree t {
    fallback {
        seq { affine(x, w = [0, 0, -1, -0.3], b = 0.01)  constant(a = [1, 0]) }
        constant(a = [0, 1])
    }
}
"""
    )
    p = load_text(text, "t.bt")
    root = p.trees[0].root
    one = run_episodes(TreePolicy(p.task, root), p.task, 40, seed=3, batch=False)
    many, _ = run_batch(p.task, root, 40, seed=3, width=7)
    assert many.returns == one.returns and many.lengths == one.lengths
    assert (many.mean, many.std, many.mean_length, many.episodes) == (one.mean, one.std, one.mean_length, one.episodes)
    assert run_episodes(TreePolicy(p.task, root), p.task, 40, seed=3).returns == one.returns  # the default path batches


def test_batched_counts_are_the_counting_policys():
    text = (
        CARTPOLE
        + """
tree t {
    fallback {
        seq { affine(x, w = [0, 0, -1, -0.3], b = 0.01)  constant(a = [1, 0]) }
        seq { affine(x, w = [1, 0, 0, 0], b = 100)  constant(a = [0, 1]) }
        constant(a = [0, 1])
    }
}
"""
    )
    p = load_text(text, "t.bt")
    root = p.trees[0].root
    counting = CountingPolicy(p.task, root)
    run_episodes(counting, p.task, 12, seed=0)
    _, batched = run_batch(p.task, root, 12, seed=0, width=5, count=True)
    assert batched.counts == counting.counts and batched.ticks == counting.ticks
    assert len(counting.counts) < 8  # the last constant never ran: its id is absent in both


def test_batched_episodes_of_a_dictionary_observation_task():
    """MiniGrid: inputs computed from the 7×7×3 view for a batch of observations."""
    from pathlib import Path

    from btc.compiler import load

    p = load(str(Path(__file__).resolve().parent.parent / "examples" / "minigrid_hand.bt"))
    root = p.trees[0].root
    one = run_episodes(TreePolicy(p.task, root), p.task, 12, seed=0, batch=False)
    many, _ = run_batch(p.task, root, 12, seed=0, width=5)
    assert many.returns == one.returns and many.lengths == one.lengths and many.success_rate == one.success_rate


@settings(max_examples=80, deadline=None)
@given(trees(), st.integers(0, 2**31 - 1))
def test_a_population_batch_gives_each_row_its_own_trees_value(case, seed):
    """Rows running trees of one shape with parameters of their own (polishing's
    candidates): each row's action is its own tree's, one row at a time, bit for bit."""
    from btc.runtime.train.polish import parameter_slots, with_parameters

    name, tree = case
    task = program(name).task
    rng = np.random.default_rng(seed)
    slots, theta = parameter_slots(tree.root)
    batch, ticks = 4, 5
    trees_ = [with_parameters(tree.root, slots, theta + rng.normal(0, 1, theta.shape)) for _ in range(batch)]
    batched = BatchPolicy(task, tree.root, batch, population=True)
    for r, t in enumerate(trees_):
        batched.load(r, t)
    single = [TreePolicy(task, t) for t in trees_]
    batched.reset(np.arange(batch))
    for p in single:
        p.reset()
    rows = np.arange(batch)
    for _ in range(ticks):
        obs = rng.normal(0.0, 2.0, (batch, *task.obs_shape))
        for r, action in zip(rows, batched.act(obs, rows)):
            assert np.array_equal(np.asarray(action), np.asarray(single[r].act(obs[r])))


def test_population_scores_are_each_trees_own():
    from btc.runtime.batch import run_population
    from btc.runtime.train.polish import parameter_slots, with_parameters

    text = (
        CARTPOLE + "tree t { fallback { seq { affine(x, w = [0, 0, -1, -0.3], b = 0.01)  constant(a = [1, 0]) }  constant(a = [0, 1]) } }"
    )
    p = load_text(text, "t.bt")
    root = p.trees[0].root
    slots, theta = parameter_slots(root)
    rng = np.random.default_rng(0)
    candidates = [with_parameters(root, slots, theta + rng.normal(0, 0.3, theta.shape)) for _ in range(5)]
    got = run_population(p.task, candidates, 3, seed=100, width=4)
    for tree, score in zip(candidates, got):
        want = run_episodes(TreePolicy(p.task, tree), p.task, 3, seed=100, batch=False)
        assert (score.returns, score.lengths, score.mean) == (want.returns, want.lengths, want.mean)


# ---- strict policies (btc eval's): a NaN the tick reads is an error at its node -----------

NAN_CONDITION = (
    CARTPOLE
    + """
tree t {
    fallback {
        affine(x, w = [1, 0, 0, 0], b = 0)
        constant(a = [1, 0])
    }
}
"""
)


def test_a_strict_policy_names_the_node_whose_argument_is_nan_in_either_interpreter():
    """An observation that holds NaN is the environment's doing: the node that reads it
    says its argument was NaN already; the batched policy names the row."""
    from btc.runtime.task import RunError

    p = load_text(NAN_CONDITION, "t.bt")
    root = p.trees[0].root
    bad = np.array([np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(RunError) as one:
        TreePolicy(p.task, root, strict=True).value(bad)
    batched = BatchPolicy(p.task, root, 3, strict=True)
    batched.reset(np.arange(3))
    with pytest.raises(RunError) as many:
        batched.act(np.stack([np.zeros(4), bad, bad]), np.arange(3))
    for e in (one.value, many.value):
        assert (
            e.message
            == "condition 'affine' got nan in its argument 'x'; the observation holds nan: check the environment and the task's inputs"
        )
        assert (e.where.line, e.where.col) == (11, 9)  # the call in the tree block
    assert (one.value.row, many.value.row) == (None, 1)
    assert TreePolicy(p.task, root).act(bad) == 0  # not strict (training's): NaN fails the condition, as ever


INPUT_HINT = (
    "from a finite observation: check its expression in the task for a log or sqrt of a negative number, "
    "a division by zero or an exp that overflows"
)


@pytest.mark.parametrize(
    "expr, message, hint",
    [
        ("log(obs)", "condition 'affine' got nan in its argument 'x'", "input 'x' is nan there, " + INPUT_HINT),
        ("obs / (obs - obs)", "condition 'affine' gave nan", "input 'x' is inf there, " + INPUT_HINT),
    ],
)
def test_a_strict_policy_blames_an_input_that_its_expression_made_non_finite(expr, message, hint):
    """Found by a probe: a NaN that the task's input expression made from a finite
    observation (log of a negative position; an inf that the node turns into NaN) was
    blamed on the observation or on the node's body; both interpreters name the input."""
    from btc.runtime.task import RunError

    text = NAN_CONDITION.replace("input x = obs as", f"input x = {expr} as")
    p = load_text(text, "t.bt")
    root = p.trees[0].root
    obs = np.array([-0.5, 0.1, 0.2, 0.3])
    with pytest.raises(RunError) as one:
        TreePolicy(p.task, root, strict=True).value(obs)
    batched = BatchPolicy(p.task, root, 2, strict=True)
    batched.reset(np.arange(2))
    with pytest.raises(RunError) as many:
        batched.act(np.stack([obs, obs]), np.arange(2))
    for e in (one.value, many.value):
        assert (e.what, e.hint) == (message, hint)
        assert (e.where.line, e.where.col) == (11, 9)  # the call in the tree block


def test_a_strict_policy_blames_an_argument_expression_over_finite_inputs():
    from btc.runtime.task import RunError

    text = NAN_CONDITION.replace("affine(x, w", "affine(log(x), w")
    p = load_text(text, "t.bt")
    with pytest.raises(RunError) as e:
        TreePolicy(p.task, p.trees[0].root, strict=True).value(np.array([-0.5, 0.1, 0.2, 0.3]))
    assert e.value.what == "condition 'affine' got nan in its argument 'x'"
    assert e.value.hint == "the inputs are finite there: check the argument's expression for a log or sqrt of a negative number or a 0/0"


def test_a_strict_evaluation_scores_a_finite_tree_exactly_as_before():
    text = CARTPOLE + "tree t {\n    fallback {\n        affine(x, w = [0.1, 0.5, 10, 2], b = 0)\n        constant(a = [1, 0])\n    }\n}\n"
    p = load_text(text, "t.bt")
    root = p.trees[0].root
    for batch in (False, True):
        strict = run_episodes(TreePolicy(p.task, root, strict=True), p.task, 8, seed=5, batch=batch)
        plain = run_episodes(TreePolicy(p.task, root), p.task, 8, seed=5, batch=batch)
        assert strict.returns == plain.returns and strict.lengths == plain.lengths


def test_a_strict_batch_names_the_nan_argument_beside_a_constant_one():
    """A constant argument has no batch axis (row 4 of it is no row): the row's own
    argument is the one named."""
    from btc.runtime.task import RunError

    text = 'task p {\n    env     = gym("Pendulum-v1")\n    input s = obs\n}\n'
    aim = "action aim(goal: vec, s: vec[len(goal)]) {\n    return [dot(goal, s)]\n}\n"
    p = load_text(text + aim + "tree t {\n    aim([1, 0, 0], s)\n}\n", "p.bt")
    batched = BatchPolicy(p.task, p.trees[0].root, 6, strict=True)
    batched.reset(np.arange(6))
    obs = np.zeros((6, 3))
    obs[4, 1] = np.nan
    with pytest.raises(RunError) as e:
        batched.act(obs, np.arange(6))
    assert e.value.row == 4 and e.value.what == "action 'aim' got nan in its argument 's'"
