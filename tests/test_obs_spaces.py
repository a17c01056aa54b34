"""Observations that are not a Box: a Discrete one (FrozenLake's cell index) and a tuple
(Blackjack's player sum, dealer card and usable ace) read as the flat vector of their
entries; the tick interpreter, the Python export and the C export take them raw, as
gymnasium gives them, and agree action for action in real episodes."""

from __future__ import annotations

import ctypes
import importlib.util
import subprocess

import export_support as es
import gymnasium as gym
import numpy as np
import pytest
from click.testing import CliRunner

import btc
from btc.compiler import CompileError, load_text
from btc.compiler.backends import export
from btc.compiler.cli import main

GRAMMAR = """
grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""

# Non-slippery FrozenLake 4x4 (SFFF / FHFH / FFFH / HFFG): down from cells 0, 4 and 9,
# right from the others: 0 4 8 9 13 14 15, around the holes.
FROZENLAKE = (
    """task frozenlake {
    env     = gym("FrozenLake-v1", is_slippery = false)
    input x = obs[0] == [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
    actions = [left, down, right, up]
    success = episode_return >= 1
}
"""
    + GRAMMAR
    + """
tree around_the_holes {
    fallback {
        seq {
            affine(x, w = [1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], b = -0.5)
            constant(a = [0, 1, 0, 0])
        }
        constant(a = [0, 0, 1, 0])
    }
}
"""
)

# Blackjack's basic "stick from 17": hit below it, and on a soft hand below 18.
BLACKJACK = (
    """task blackjack {
    env     = gym("Blackjack-v1")
    input x = obs as [player, dealer, usable_ace]
    actions = [stick, hit]
}
"""
    + GRAMMAR
    + """
tree from_17 {
    fallback {
        seq {
            affine(x, w = [1, 0, -1], b = -16.5)
            constant(a = [1, 0])
        }
        constant(a = [0, 1])
    }
}
"""
)


@pytest.fixture(scope="module")
def frozenlake():
    return load_text(FROZENLAKE, "frozenlake.bt")


@pytest.fixture(scope="module")
def blackjack():
    return load_text(BLACKJACK, "blackjack.bt")


def check_output(text: str, tmp_path) -> list:
    (tmp_path / "task.bt").write_text(text, encoding="utf-8")
    result = CliRunner().invoke(main, ["check", str(tmp_path / "task.bt")])
    assert result.exit_code == 0, result.output
    return result.stdout.splitlines()


def test_a_discrete_or_tuple_observation_reads_as_the_vector_of_its_entries(frozenlake, blackjack, tmp_path):
    assert frozenlake.task.obs_shape == (1,) and frozenlake.task.input("x").width == 16
    assert blackjack.task.obs_shape == (3,) and [f.key for f in blackjack.task.obs_fields] == [0, 1, 2]
    assert list(btc.input_vector(blackjack, (15, 10, 1))) == [15.0, 10.0, 1.0]
    assert list(btc.input_vector(frozenlake, 2)) == [1.0 if i == 2 else 0.0 for i in range(16)]
    lines = check_output(BLACKJACK, tmp_path)
    assert lines[1] == "task blackjack: Blackjack-v1, observation (int, int, int), read as vec[3], 2 discrete actions (stick, hit)"
    lines = check_output(FROZENLAKE, tmp_path)
    assert lines[1] == (
        "task frozenlake: FrozenLake-v1, observation a Discrete's int, read as vec[1], 4 discrete actions (left, down, right, up)"
    )


def test_the_trees_play_their_tasks(frozenlake, blackjack):
    score = btc.evaluate(frozenlake, episodes=3)
    assert score.success_rate == 1.0 and score.lengths == [6, 6, 6]
    cards = btc.evaluate(blackjack, episodes=2000)
    assert -0.2 < cards.mean < 0.0  # the basic strategy's house edge is a few percent


def test_a_tuple_with_an_entry_btc_cannot_read_is_refused():
    class Cards(gym.Env):
        observation_space = gym.spaces.Tuple((gym.spaces.Discrete(3), gym.spaces.MultiBinary(2)))
        action_space = gym.spaces.Discrete(2)

    gym.register("btc-test/Cards-v0", entry_point=Cards)
    text = 'task cards {\n    env     = gym("btc-test/Cards-v0")\n    input x = obs\n}\n' + GRAMMAR
    with pytest.raises(CompileError) as e:
        load_text(text, "cards.bt")
    assert str(e.value).startswith(
        "cards.bt:2:15: error: btc-test/Cards-v0's observation space is Tuple(Discrete(3), MultiBinary(2)); "
        "btc reads a tuple of Box and Discrete spaces, and entry 1 is MultiBinary(2)"
    )


def interpreter_steps(program, episodes: int) -> list:
    return es.interpreter_actions(program, program.task.env_id, episodes, **program.task.env_kwargs)


def python_policy(program, tmp_path, name: str):
    files = export(program, program.trees[0], "python", name=name)
    (tmp_path / f"{name}.py").write_text(files[f"{name}.py"], encoding="utf-8")
    spec = importlib.util.spec_from_file_location(name, tmp_path / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.Policy()


@pytest.mark.parametrize("which", ["frozenlake", "blackjack"])
def test_python_export_takes_the_raw_observation(which, request, tmp_path):
    program = request.getfixturevalue(which)
    policy = python_policy(program, tmp_path, f"{which}_policy")
    steps = interpreter_steps(program, 30)
    policy.reset()
    assert [policy.act(obs) for obs, _ in steps] == [a for _, a in steps]


@es.needs_gcc
@pytest.mark.parametrize("which", ["frozenlake", "blackjack"])
def test_c_export_takes_the_entries_as_ints(which, request, tmp_path):
    program = request.getfixturevalue(which)
    files = export(program, program.trees[0], "c", name=which)
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    entries = len(program.task.obs_fields)
    params = ", ".join(f"int obs_{i}" for i in range(entries))
    assert f"int {which}_act({which}_state *s, {params});" in files[f"{which}.h"]
    lib_path = tmp_path / f"lib{which}.so"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC"]
    subprocess.run(["gcc", *flags, "-o", str(lib_path), str(tmp_path / f"{which}.c"), "-lm"], check=True, capture_output=True)
    lib = ctypes.CDLL(str(lib_path))
    act = getattr(lib, f"{which}_act")
    act.argtypes = [ctypes.c_void_p] + [ctypes.c_int] * entries
    act.restype = ctypes.c_int
    state = ctypes.create_string_buffer(4096)
    getattr(lib, f"{which}_reset")(state)
    steps = interpreter_steps(program, 30)
    ints = lambda obs: [int(obs)] if entries == 1 else [int(v) for v in obs]  # noqa: E731
    assert [act(state, *ints(obs)) for obs, _ in steps] == [a for _, a in steps]


def test_btcpp_export_observes_the_entries(blackjack):
    header = export(blackjack, blackjack.trees[0], "btcpp", name="bj")["bj_nodes.hpp"]
    assert "void observe(int obs_0, int obs_1, int obs_2)" in header


def test_synthesis_trains_on_a_tuple_observation():
    result = btc.synthesize(load_text(BLACKJACK, "blackjack.bt"), search=2048, finetune=1024, eval_episodes=20)
    assert result.score.episodes == 20 and -1.0 <= result.score.mean <= 1.0
    assert btc.evaluate(result, episodes=20).returns == result.score.returns


def test_a_list_of_strings_is_a_keyword_argument():
    """FrozenLake's own map, ``desc = ["SF", "HG"]``: right from the start, then down to
    the goal (a list of strings was refused as if it had to be numbers)."""
    program = load_text(
        """task tiny {
    env     = gym("FrozenLake-v1", desc = ["SF", "HG"], is_slippery = false)
    input x = obs[0] == [0, 1]
    actions = [left, down, right, up]
}
tree right_then_down {
    fallback {
        seq { affine(x, w = [1, 0], b = -0.5) constant(a = [0, 0, 1, 0]) }
        constant(a = [0, 1, 0, 0])
    }
}
""",
        "tiny.bt",
    )
    assert program.task.env_kwargs["desc"] == ["SF", "HG"]
    score = btc.evaluate(program, episodes=2)
    assert score.returns == [1.0, 1.0] and score.mean_length == 2


class _StartedActions(gym.Env):
    """Actions 5, 6, 7 (``Discrete(3, start=5)``); an episode of 10 steps pays 1 for action 7."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Discrete(3, start=5)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        assert self.action_space.contains(action), f"action {action!r} is not one of {self.action_space}'s"
        self.t += 1
        return self.observation_space.sample(), float(action == 7), False, self.t >= 10, {}


def test_a_discrete_action_space_that_starts_past_0_gets_its_own_actions(tmp_path):
    """Found by a probe: Discrete(3, start=5) got actions 0-2 (an internal error where the
    environment checks them, wrong actions where it does not)."""
    gym.register("btc-test/Started-v0", entry_point=_StartedActions)
    task = 'task started {\n    env     = gym("btc-test/Started-v0")\n    input x = obs\n    actions = [a, b, c]\n}\n'
    program = load_text(task + "tree t { constant(a = [0, 0, 1]) }\n", "started.bt")
    assert btc.evaluate(program, episodes=2).mean == 10.0
    policy = btc.Policy(program)
    assert policy.act(policy.make_env().reset(seed=0)[0]) == 7
    assert python_policy(program, tmp_path, "started_policy").act([0.0, 0.0]) == 7
    picked = load_text(task.replace("[a, b, c]", "subset(a = 5, c = 7)") + "tree t { constant(a = [0, 1]) }\n", "picked.bt")
    assert btc.evaluate(picked, episodes=1).mean == 10.0
    with pytest.raises(CompileError, match="action index 0 is out of range: btc-test/Started-v0 has 3 actions, 5 to 7"):
        load_text(task.replace("[a, b, c]", "subset(a = 0)") + "tree t { constant(a = [1]) }\n", "wrong.bt")


def test_a_space_with_no_component_is_refused_at_env():
    """Found by a probe: Box(shape=(0,)) passed the check and failed in training."""
    for name, obs, act in (("NoObs", (0,), (1,)), ("NoAct", (1,), (0,))):

        class Empty(gym.Env):
            observation_space = gym.spaces.Box(-1.0, 1.0, obs)
            action_space = gym.spaces.Box(-1.0, 1.0, act)

        gym.register(f"btc-test/{name}-v0", entry_point=Empty)
        with pytest.raises(CompileError) as e:
            load_text(f'task t {{\n    env     = gym("btc-test/{name}-v0")\n    input x = obs\n}}\n', "empty.bt")
        what = (
            "observation space Box([], [], (0,), float32) holds no number"
            if obs == (0,)
            else "action space Box([], [], (0,), float32) has no component"
        )
        assert str(e.value).startswith(f"empty.bt:2:15: error: btc-test/{name}-v0's {what}")


def test_whole_numbers_written_as_such_reach_the_environment_as_ints():
    """Found by a probe: ``size = 4 + 4`` and ``b = -3`` reached gym.make as 8.0 and -3.0,
    which MiniGrid refuses (max_steps must be an int)."""
    program = load_text(
        'task room {\n    env     = gym("MiniGrid-Empty-5x5-v0", size = 4 + 4)\n    input x = obs["direction"]\n'
        "    actions = subset(left = 0, right = 1, forward = 2)\n}\n",
        "room.bt",
    )
    assert program.task.env_kwargs == {"size": 8} and type(program.task.env_kwargs["size"]) is int
    from btc.compiler._parse import parse_expr
    from btc.compiler._task_check import _literal

    kinds = {text: _literal(parse_expr("kw.bt", text)) for text in ("-3", "2 * 3 - 1", "[1, -2]", "8 / 2", "1e3", "3.0", "-1.5")}
    assert kinds == {"-3": -3, "2 * 3 - 1": 5, "[1, -2]": [1, -2], "8 / 2": 4.0, "1e3": 1000.0, "3.0": 3.0, "-1.5": -1.5}
    assert [type(kinds[t]) for t in ("-3", "8 / 2", "1e3")] == [int, float, float] and type(kinds["[1, -2]"][0]) is int


class _WrongKey(gym.Env):
    """A dictionary observation whose "pos" (Box (2,)) comes back of shape (3,)."""

    observation_space = gym.spaces.Dict({"pos": gym.spaces.Box(-1.0, 1.0, (2,)), "room": gym.spaces.Discrete(3)})
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return {"pos": np.zeros(3, dtype=np.float32), "room": 0}, {}

    def step(self, action):
        return {"pos": np.zeros(3, dtype=np.float32), "room": 0}, 0.0, False, True, {}


def test_a_dictionary_key_of_another_shape_than_its_space_is_the_environments_error():
    """Found by a probe (with a Box): a key of another shape than its space's shifted every
    key after it in the flat vector; it is refused as the environment's error."""
    gym.register("btc-test/WrongKey-v0", entry_point=_WrongKey)
    program = load_text(
        'task t {\n    env     = gym("btc-test/WrongKey-v0")\n    input x = obs["pos"]\n}\ntree t { constant() }\n', "key.bt"
    )
    with pytest.raises(CompileError) as e:
        btc.evaluate(program, episodes=1)
    assert e.value.span is None and str(e.value) == (
        "btc: error: the environment returned an observation whose key 'pos' has shape (3,) from reset(), where its observation_space"
        " says (2,); fix the environment's observations or its observation_space"
    )


def test_the_tasks_env_takes_an_action_as_a_0_d_array(frozenlake):
    """What stable-baselines3's ``predict`` returns for one observation: FrozenLake indexes
    its transition table with the action, and a 0-d array is unhashable."""
    env = frozenlake.make_env()
    env.reset(seed=0)
    obs, *_ = env.step(np.array(1))  # down, from cell 0 of the non-slippery lake
    assert obs.tolist() == [4.0]


def test_synthesis_trains_on_an_image_observation():
    """Found writing a pixel task: the critic, an MLP over the raw observation, was fed
    CarRacing's 96 × 96 × 3 frames unflattened (an internal error at the first update);
    it reads each frame row-major as one vector now.  The tree reads features of the
    frame: sums and means of patches (`sum` and `mean` take any array)."""
    pytest.importorskip("Box2D")
    program = btc.loads(
        """task car {
    env     = gym("CarRacing-v3", continuous = false)
    input x = [mean(obs[66:77, 44:52, 1]) / 255, sum(obs[60:84, 40:56, 0] > 200) / 384] as [green, red]
}
grammar {
    BT   := fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""
    )
    assert program.task.obs_shape == (96, 96, 3)
    result = btc.synthesize(program, depth=2, search=128, finetune=0, eval_episodes=1, envs=2, rollout=64)
    assert result.env_steps == 128 and np.isfinite(result.score.mean)
