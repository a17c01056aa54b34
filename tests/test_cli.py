"""The command line through click's CliRunner: exit codes, output, --json."""

import json

import gymnasium as gym
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, GOLDEN

from btc.compiler.cli import main

HAND = str(EXAMPLES / "cartpole_hand.bt")


def invoke(*args):
    return CliRunner().invoke(main, list(args))


def test_check_describes_task_inputs_grammar_and_graph():
    result = invoke("check", str(EXAMPLES / "cartpole.bt"))
    assert result.exit_code == 0
    out = result.output
    assert "task cartpole: CartPole-v1, observation vec[4], 2 discrete actions (push_left, push_right)" in out
    assert "x  vec[4]  cart_pos, cart_vel, pole_angle, pole_vel" in out
    assert "BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act" in out
    assert "derivation graph at depth 3: 17 nodes, 10 node calls, 38 parameters" in out


def test_check_lists_a_grammars_initial_values_so_two_productions_read_apart(tmp_path):
    """``constant(a = [0, 1]) | constant(a = [1, 0])`` are two productions: the listing
    (and architectures.txt, which labels productions the same way) writes each one's
    initial value, as the file does."""
    source = (EXAMPLES / "cartpole.bt").read_text().replace("Act  := constant()", "Act  := constant(a = [0, 1]) | constant(a = [1, 0])")
    path = tmp_path / "inits.bt"
    path.write_text(source)
    result = invoke("check", str(path))
    assert result.exit_code == 0, result.output
    assert "Act  := constant(a = [0, 1]) | constant(a = [1, 0])" in result.output


def test_eval_hand_tree_scores_500_over_100_episodes():
    result = invoke("eval", HAND, "--episodes", "100", "--json")
    assert result.exit_code == 0
    score = json.loads(result.output)
    assert set(score) == {"mean", "std", "episodes", "mean_length", "success_rate", "env_id", "seed", "returns"}
    assert score["mean"] == 500.0 and score["episodes"] == 100 and score["success_rate"] == 1.0
    assert score["env_id"] == "CartPole-v1" and score["seed"] == 0 and score["returns"] == [500.0] * 100


def test_eval_text_output_and_other_env():
    result = invoke("eval", HAND, "-n", "3", "--env", "CartPole-v0")
    assert result.exit_code == 0
    assert result.output.startswith("cartpole on CartPole-v0: 200.00 ± 0.00 over 3 episodes, mean length 200.0")


def test_eval_seed_chooses_the_episodes(tmp_path):
    """Episode i starts from reset(seed = SEED + i): the same seed repeats the returns, and
    --seed 4 starts where --seed 3's second episode did (a tree whose return depends on
    the start, unlike the hand CartPole tree that scores 500 from every one)."""
    path = tmp_path / "pid.bt"
    path.write_text(PID_TREE)

    def returns(seed):
        result = invoke("eval", str(path), "-n", "3", "--seed", str(seed), "--json")
        assert result.exit_code == 0, result.output
        return json.loads(result.output)["returns"]

    a, b, c = returns(3), returns(3), returns(4)
    assert a == b and len(set(a)) == 3
    assert c[:2] == a[1:] and c[0] != a[0]


def test_eval_unknown_env_is_a_user_error():
    result = invoke("eval", HAND, "--env", "CartPole-v9")
    assert result.exit_code == 1
    assert "unknown gymnasium environment 'CartPole-v9'; did you mean 'CartPole-v1'?" in result.output


def test_eval_env_with_other_spaces_is_a_user_error():
    result = invoke("eval", HAND, "--env", "Pendulum-v1")
    assert result.exit_code == 1
    assert result.output.startswith("btc: error: Pendulum-v1's observations are Box(")
    assert result.output.endswith(", but task 'cartpole' reads vec[4]\n")


def test_eval_env_as_a_bare_id_is_that_environment_without_the_tasks_keywords(tmp_path):
    """``--env ID`` is ``gym.make(ID)``: the task's keyword arguments belong to its own
    environment (they made MountainCar-v0 fail with an internal error, and kept
    CartPole-v0 at this task's 100-step limit)."""
    path = tmp_path / "short.bt"
    path.write_text(
        (EXAMPLES / "cartpole_hand.bt")
        .read_text()
        .replace('gym("CartPole-v1")', 'gym("CartPole-v1", sutton_barto_reward = true, max_episode_steps = 100)')
    )
    own = invoke("eval", str(path), "-n", "2")
    assert own.exit_code == 0 and "0.00 ± 0.00 over 2 episodes, mean length 100.0" in own.output  # the task's keywords hold there
    other = invoke("eval", str(path), "-n", "2", "--env", "CartPole-v0")
    assert other.exit_code == 0 and other.output.startswith("cartpole on CartPole-v0: 200.00 ± 0.00 over 2 episodes")
    wrong = invoke("eval", str(path), "--env", "MountainCar-v0")
    assert wrong.exit_code == 1 and wrong.output.startswith("btc: error: MountainCar-v0's observations are Box(")


def test_eval_file_without_tree():
    result = invoke("eval", str(EXAMPLES / "cartpole.bt"))
    path = EXAMPLES / "cartpole.bt"
    assert result.exit_code == 1
    assert result.output == f"{path}: error: no tree block: write one, or run `btc synth {path} -o DIR` to make one\n"


def test_show_prints_readable_tree():
    result = invoke("show", HAND)
    assert result.exit_code == 0
    assert result.output == (
        "cartpole (a tick that runs no action: push_left)\n"
        "? fallback\n"
        "├── → seq\n"
        "│   ├── 0.10·cart_pos + 0.50·cart_vel + 10.00·pole_angle + 2.00·pole_vel ≥ 0\n"
        "│   └── push_right\n"
        "└── push_left\n"
    )


PID_TREE = """
task pendulum {
    env     = gym("Pendulum-v1")
    input s = obs as [cos_theta, sin_theta, theta_dot]
    actions = [torque]
}

tree pendulum {
    fallback {
        seq {
            affine(s, w = [0.30000000000000004, 0, 0], b = -0.2857142857142857)
            pid(s, [1, 0, 0], kp = [[-2.0000000000000004, -12.123456789, -1.5]], ki = [[0, 0.0012345, 0]], kd = [[0, 0.5, 0.25]])
        }
        constant(a = [1.7320508075688772])
    }
}
"""


def test_show_prints_pid_and_linear_actions_as_formulas(tmp_path):
    """A pid action as kp·e + ki·Σe + kd·Δe over the error's components (e = goal - s),
    an affine action (linear) as a formula over the inputs, one per action component;
    the numbers rounded for people (the file keeps them exact)."""
    path = tmp_path / "pid.bt"
    path.write_text(PID_TREE)
    result = invoke("show", str(path))
    assert result.exit_code == 0
    assert result.output == (
        "pendulum (a tick that runs no action: zero action)\n"
        "? fallback\n"
        "├── → seq\n"
        "│   ├── 0.30·cos_theta - 0.29 ≥ 0\n"
        "│   └── PID(e = [1, 0, 0] - s): torque = -2.00·e.cos_theta - 12.12·e.sin_theta - 1.50·e.theta_dot"
        " + 1.2e-03·Σe.sin_theta + 0.50·Δe.sin_theta + 0.25·Δe.theta_dot\n"
        "└── torque = 1.73\n"
    )


def test_show_prints_a_node_that_is_not_affine_as_its_call(tmp_path):
    path = tmp_path / "tanh.bt"
    path.write_text(
        PID_TREE.replace("constant(a = [1.7320508075688772])", "squash(s, k = [0.5, 0.123456, 2])")
        + "\naction squash(x: vec) {\n    param k: vec[len(x)] = 0\n    return tanh(dot(k, x))\n}\n"
    )
    result = invoke("show", str(path))
    assert result.exit_code == 0, result.output
    assert result.output.endswith("└── squash(s, k = [0.50, 0.12, 2.00])\n")


SHOW_BY_FORM = """
condition at_edge(x: vec) {
    return (abs(x[0]) > 2) - 0.5
}
condition in_band(x: vec) {
    return min(x[0] + 1, 5 - x[0])
}
condition is_cell(c: vec) {
    param t: real = 0
    return (c[0] == 3) - 0.5 + t
}
action idle(x: vec) {
    param k: act = 0
    return k
}
task cp {
    env     = gym("CartPole-v1")
    input x = obs as [pos, vel, ang, angvel]
    actions = [left, right]
}
tree t {
    fallback {
        seq { at_edge(x) idle(x, k = [1, 0]) }
        seq { in_band(x) constant(a = [0, 1]) }
        seq { is_cell(x) constant(a = [0, 1]) }
        seq { affine(x * 2 - 1, w = [1, 0, 0, 0], b = 0) constant(a = [0, 1]) }
        constant(a = [1, 0])
    }
}
"""


def test_show_prints_a_formula_only_where_the_node_is_affine_by_its_form(tmp_path):
    """A comparison or a min is not affine, though its value at the probes near 0 says
    it is (``(c[0] == 3) - 0.5`` was shown as "-0.50 ≥ 0", never succeeding); an action
    whose body does not read its argument is its constant (it raised KeyError)."""
    path = tmp_path / "forms.bt"
    path.write_text(SHOW_BY_FORM)
    result = invoke("show", str(path))
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[2:] == [
        "├── → seq",
        "│   ├── at_edge(x) ≥ 0",
        "│   └── left",
        "├── → seq",
        "│   ├── in_band(x) ≥ 0",
        "│   └── right",
        "├── → seq",
        "│   ├── is_cell(x, t = 0.00) ≥ 0",
        "│   └── right",
        "├── → seq",
        "│   ├── 2.00·pos - 1.00 ≥ 0",
        "│   └── right",
        "└── left",
    ]


def test_a_task_of_a_discrete_observation_and_no_input_reads_obs(tmp_path):
    path = tmp_path / "lake.bt"
    path.write_text('task lake {\n    env = gym("FrozenLake-v1")\n}\ntree t { constant(a = [1, 0, 0, 0]) }\n')
    result = invoke("check", str(path))
    assert result.exit_code == 0, result.output
    assert "  obs  vec[1]" in result.output  # it said "a dictionary observation: … obs[\"None\"]"


def test_missing_file_is_a_user_error():
    result = invoke("check", "no/such/file.bt")
    assert result.exit_code == 1
    assert result.output == "no/such/file.bt: error: cannot read this file: No such file or directory\n"


def test_usage_errors_exit_2():
    assert invoke("eval", HAND, "--episodes", "0").exit_code == 2
    assert invoke("frobnicate").exit_code == 2
    assert invoke("check").exit_code == 2


def test_help_has_examples():
    for cmd in ("check", "eval", "show"):
        result = invoke(cmd, "--help")
        assert result.exit_code == 0 and "Example" in result.output


def test_eval_json_is_valid_json_where_a_report_is_not_finite(tmp_path):
    """JSON has no NaN: a report of 0/0 is null in --json (it printed NaN, which strict
    parsers refuse)."""
    path = tmp_path / "nan.bt"
    text = (EXAMPLES / "cartpole_hand.bt").read_text()
    path.write_text(text.replace("    input x", "    report  ratio = (obs[0] - obs[0]) / (obs[0] - obs[0])\n    input x", 1))
    result = invoke("eval", str(path), "-n", "2", "--json")
    assert result.exit_code == 0, result.output
    metric = json.loads(result.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))["metrics"]["ratio"]
    assert metric == {"mean": None, "std": None, "values": [None, None]}


def test_eval_warns_where_the_episodes_may_never_end(tmp_path):
    """Found by a probe: ``--env 'gym("CartPole-v1", max_episode_steps = -1)'`` (no step
    limit) ticked a balancing tree for ever without a word; the warning comes first now."""
    path = tmp_path / "falls.bt"  # a tree that pushes left only: the pole falls within a few dozen steps
    path.write_text((EXAMPLES / "cartpole_hand.bt").read_text().split("tree ")[0] + "tree falls { constant(a = [1, 0]) }\n")
    unlimited = 'gym("CartPole-v1", max_episode_steps = -1)'
    r = invoke("eval", str(path), "-n", "2", "--env", unlimited)
    assert r.exit_code == 0 and r.output.startswith("--env: warning: CartPole-v1 declares no step limit, so btc ends its episodes after")
    path.write_text(path.read_text().replace('gym("CartPole-v1")', unlimited))
    r = invoke("eval", str(path), "-n", "2")
    assert r.exit_code == 0 and "falls.bt:3:15: warning: CartPole-v1 declares no step limit" in r.output
    assert "falls on CartPole-v1: " in invoke("eval", str(path), "-n", "2", "--env", "CartPole-v1").output.splitlines()[0]


def test_episodes_of_an_environment_without_a_step_limit_end_at_btcs_own():
    """Found by a probe on a task no example covers: CliffWalking declares no step limit,
    and a synthesized tree that walked into the fence ticked for ever in synthesis's final
    evaluation.  btc ends such episodes after DEFAULT_STEP_LIMIT steps (truncated, as
    gymnasium's TimeLimit does), and the warning says so."""
    import btc
    from btc.runtime.envs import DEFAULT_STEP_LIMIT

    path = GOLDEN / "warnings" / "no_step_limit.bt"
    tree = "tree fence { constant(a = [1, 0, 0, 0]) }\n"  # up, from the start: into the fence for ever
    program = btc.loads(path.read_text() + tree, name=str(path))
    score = btc.evaluate(program, episodes=2)
    assert score.lengths == [DEFAULT_STEP_LIMIT, DEFAULT_STEP_LIMIT] and score.mean == -DEFAULT_STEP_LIMIT


class _Exploding(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        raise RuntimeError("the simulator exploded")


def test_an_environment_that_raises_is_the_users_error_not_btcs(tmp_path):
    """Found by a probe: an environment's own exception was reported as btc's internal
    error (exit 3); it is the environment's, named with where it was raised (exit 1)."""
    gym.register("btc-test/Exploding-v0", entry_point=_Exploding, max_episode_steps=10)
    path = tmp_path / "boom.bt"
    path.write_text('task boom {\n    env     = gym("btc-test/Exploding-v0")\n    input x = obs\n}\ntree t { constant() }\n')
    r = invoke("eval", str(path), "-n", "1")
    assert r.exit_code == 1
    assert r.output.startswith("btc: error: the environment raised RuntimeError: the simulator exploded (at test_cli.py:")
    assert ", in step; BTC_DEBUG=1 shows the traceback)" in r.output


class _Scripted(gym.Env):
    """Episodes of zero observations whose step's reward and info the subclass scripts
    (``self.t``: the step, from 1; ``self.seed``: the episode's reset seed)."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.seed = 0, seed
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(2, dtype=np.float32), self.reward(), False, False, self.info()

    def reward(self) -> float:
        return 1.0

    def info(self) -> dict:
        return {}


class _DroppedInfo(_Scripted):
    """Episodes (5 steps: registered so) whose info has "gauge" in their first two steps only."""

    def info(self) -> dict:
        return {"gauge": 1.0} if self.t < 3 else {}


gym.register("btc-test/DroppedInfo-v0", entry_point=_DroppedInfo, max_episode_steps=5)


class _WrongShape(gym.Env):
    """Observations of shape (3,) where the space says (2,): from reset, or (``late``) from the steps only."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Discrete(2)

    def __init__(self, late: bool = False):
        self.late = late

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2 if self.late else 3, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(3, dtype=np.float32), 1.0, False, False, {}


gym.register("btc-test/WrongShape-v0", entry_point=_WrongShape, max_episode_steps=10)


@pytest.mark.parametrize("late", [False, True])
def test_an_observation_of_another_shape_than_its_space_is_the_environments_error(tmp_path, late):
    """Found by a probe: an environment whose observations do not have its observation
    space's shape made btc eval read the wrong numbers (or fail inside numpy) and btc synth
    fail inside gymnasium's vector env; both say what the environment returned (exit 1)."""
    path = tmp_path / "shape.bt"
    env = f'gym("btc-test/WrongShape-v0", late = {"true" if late else "false"})'
    path.write_text(f"task shape {{\n    env     = {env}\n    input x = obs\n}}\n")
    path.write_text(path.read_text() + "grammar {\n    BT := constant()\n}\ntree t { constant(a = [1, 0]) }\n")
    where = "step()" if late else "reset()"
    expected = (
        f"btc: error: the environment returned an observation of shape (3,) from {where}, where its observation_space says (2,); "
        "fix the environment's observations or its observation_space\n"
    )
    for args in (
        ["eval", str(path), "-n", "1"],
        ["eval", str(path), "-n", "3"],
        ["synth", str(path), "-o", str(tmp_path / "out"), "--search", "256"],
    ):
        r = invoke(*args)
        assert r.exit_code == 1, r.output
        assert r.output.endswith(expected) and "internal error" not in r.output


NAN_TREES = {
    # an action that is inf - inf once |theta_dot| passes 1.8: at step 4 of the episodes from seeds 0 and 1
    "action": (
        'task p {\n    env     = gym("Pendulum-v1")\n    input s = obs as [cos_theta, sin_theta, theta_dot]\n}\n'
        "action boom(s: vec) {\n    return [s[2] * 1e308 - s[2] * 1e308 + 2]\n}\n"
        "tree t {\n    boom(s)\n}\n",
        "t.bt:9:5: error: action 'boom' gave nan at step 4 of the episode from reset(seed = {seed})",
        "        boom(s)\n        ^~~~~~~",
    ),
    # a condition that is 0/0 at every state
    "condition": (
        (EXAMPLES / "cartpole_hand.bt").read_text().split("tree ")[0]
        + "condition odd(x: vec) {\n    return (x[0] - x[0]) / (x[0] - x[0])\n}\n"
        + "tree t {\n    fallback {\n        odd(x)\n        constant(a = [1, 0])\n    }\n}\n",
        "t.bt:14:9: error: condition 'odd' gave nan at step 1 of the episode from reset(seed = {seed})",
        "            odd(x)\n            ^~~~~~",
    ),
}


@pytest.mark.filterwarnings("error::RuntimeWarning")  # numpy's 0/0 and overflow warnings stay in the tick
@pytest.mark.parametrize("kind", sorted(NAN_TREES))
@pytest.mark.parametrize("episodes", ["1", "3"])  # the one-episode interpreter, and the batched one (runtime/batch.py)
def test_a_node_that_gives_nan_stops_eval_with_an_error_at_the_node(tmp_path, monkeypatch, kind, episodes):
    """Found by a probe: a tree whose node gave NaN printed numpy's RuntimeWarnings and a
    score of nan ± nan with exit status 0; eval stops at the node's call in the tree,
    naming the step and the episode's seed, and exits 1."""
    text, first, caret = NAN_TREES[kind]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.bt").write_text(text)
    for seed in ("0", "1"):
        r = invoke("eval", "t.bt", "-n", episodes, "--seed", seed)
        assert r.exit_code == 1, r.output
        hint = "check its body for a 0/0, inf - inf, 0 * inf, or a log or sqrt of a negative number that this state reaches, and its parameters"
        assert r.output == f"{first.format(seed=seed)}; {hint}\n{caret}\n"


class _TextInfo(_Scripted):
    """Episodes (5 steps) whose info holds text, a dictionary, and "late", a number that is
    text from step 3 on."""

    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def info(self) -> dict:
        return {"gauge": 1.0, "name": "abc", "stats": {"a": 1.0}, "late": 1.0 if self.t < 3 else "abc"}


class _TextGauge(_TextInfo):
    def info(self) -> dict:
        return {"gauge": "x"}


gym.register("btc-test/TextInfo-v0", entry_point=_TextInfo, max_episode_steps=5)
gym.register("btc-test/TextGauge-v0", entry_point=_TextGauge, max_episode_steps=5)


@pytest.mark.parametrize(("key", "holds"), [("name", "text ('abc')"), ("stats", "a dictionary")])
@pytest.mark.parametrize("bare", [False, True])
def test_an_info_key_that_is_not_a_number_is_named_so(key, holds, bare):
    """Found by a probe: reading an info key whose value is text or a dictionary said
    'info' had no such key (or, read bare as ``name``, "unknown name"), in a report and
    in a skill's reward alike."""
    from btc.compiler import CompileError, load_text

    read = key if bare else f'info["{key}"]'
    report = f'task t {{\n    env     = gym("btc-test/TextInfo-v0")\n    input x = obs\n    report  g = {read}\n}}\n'
    skill = f'skill s {{\n    env    = gym("btc-test/TextInfo-v0")\n    reward = {read}\n}}\n'
    for text, line, col, where in ((report, 4, 17, "report 'g'"), (skill, 3, 14, "the reward of skill 's'")):
        with pytest.raises(CompileError) as e:
            load_text(text, "info.bt")
        source = text.split("\n")[line - 1]
        if bare:
            message = f"'{key}' cannot be read in {where}: the step's info key \"{key}\" is {holds}, which btc cannot read;"
            message, caret = message + ' its numeric keys are "gauge", "late"', " " * (col - 1) + "^" + "~" * (len(key) - 1)
        else:
            message = (
                f"key \"{key}\" of 'info' is {holds}, which btc cannot read:" + ' read one of its numeric keys instead, "gauge", "late"'
            )
            col += 5
            caret = " " * (col - 1) + "^" + "~" * (len(key) + 1)
        assert e.value.report() == f"info.bt:{line}:{col}: error: {message}\n    {source}\n    {caret}"


LAST_STEP = {
    "dropped": (
        "DroppedInfo",
        "gauge",
        "which the last step (step 5) did not return in the episode from reset(seed = 0); a report reads the"
        " info of its episode's last step: read a key the environment returns at every step",
    ),
    "text": (
        "TextInfo",
        "late",
        "which is text ('abc') at the last step (step 5) in the episode from reset(seed = 0); btc reads info"
        " values that are numbers, vectors or matrices: read a key that holds one at every step",
    ),
}


@pytest.mark.parametrize("case", list(LAST_STEP))
@pytest.mark.parametrize("episodes", ["1", "3"])  # one at a time, and side by side (runtime/batch.py)
def test_a_reports_info_key_unreadable_at_the_last_step_is_an_error_at_the_report(tmp_path, case, episodes):
    """Found by a probe: a report reading an info key that the environment's first step
    returns as a number (so the file checks) but its last step drops, or returns as text,
    was an internal error (exit 3)."""
    env, key, why = LAST_STEP[case]
    path = tmp_path / "last.bt"
    read = f'info["{key}"]'
    path.write_text(
        f'task t {{\n    env     = gym("btc-test/{env}-v0")\n    input x = obs\n    report  g = {read}\n}}\ntree t {{ constant() }}\n'
    )
    r = invoke("eval", str(path), "-n", episodes)
    assert r.exit_code == 1
    assert (
        r.output == f"{path}:4:17: error: report 'g' reads {read}, {why}\n        report  g = {read}\n{' ' * 20}^{'~' * (len(read) - 1)}\n"
    )


def test_a_reports_info_key_that_is_text_in_another_environment_is_named_so(tmp_path):
    path = tmp_path / "gauge.bt"
    path.write_text(
        'task t {\n    env     = gym("btc-test/TextInfo-v0")\n    input x = obs\n    report  g = info["gauge"]\n}\ntree t { constant() }\n'
    )
    r = invoke("eval", str(path), "-n", "1", "--env", "btc-test/TextGauge-v0")
    assert r.exit_code == 1
    assert r.output == "btc: error: btc-test/TextGauge-v0's info['gauge'] is text ('x'), which btc cannot read, but report 'g' reads it\n"


class _NaNReward(_Scripted):
    """Episodes (5 steps) whose third step's reward is NaN where the seed is odd (infinite
    where the class says so)."""

    bad = np.nan

    def reward(self) -> float:
        return self.bad if self.seed is not None and self.seed % 2 == 1 and self.t == 3 else 1.0


class _InfReward(_NaNReward):
    bad = -np.inf


gym.register("btc-test/NaNReward-v0", entry_point=_NaNReward, max_episode_steps=5)
gym.register("btc-test/InfReward-v0", entry_point=_InfReward, max_episode_steps=5)
NAN_REWARD = 'task t {\n    env     = gym("btc-test/NaNReward-v0")\n    input x = obs\n}\n'


@pytest.mark.parametrize("args", [["-n", "1", "--seed", "1"], ["-n", "3"]])  # one at a time, and side by side
def test_a_nan_reward_stops_eval_naming_the_step_and_the_episode(tmp_path, args):
    """Found by a probe: an environment's NaN reward made btc eval print a score of nan, exit 0."""
    path = tmp_path / "nan.bt"
    path.write_text(NAN_REWARD + "tree t { constant() }\n")
    assert invoke("eval", str(path), "-n", "1").output.startswith("t on btc-test/NaNReward-v0: 5.00 ± 0.00 over 1 episodes")
    r = invoke("eval", str(path), *args)
    assert r.exit_code == 1
    assert r.output == (
        "btc: error: the environment returned a reward of nan at step 3 of the episode from reset(seed = 1);"
        " its step must return a finite number: fix the environment's reward\n"
    )
    path.write_text(NAN_REWARD.replace("NaNReward", "InfReward") + "tree t { constant() }\n")
    r = invoke("eval", str(path), *args)
    assert r.exit_code == 1 and r.output.startswith("btc: error: the environment returned a reward of -inf at step 3 of")


def test_eval_unknown_tree_names_the_trees():
    result = invoke("eval", HAND, "--tree", "nope")
    assert result.exit_code == 1
    assert result.output == f"{HAND}: error: no tree 'nope': its trees are cartpole\n"
