"""MiniGrid: dictionary observations, integer grids, the language's comparisons, any/all,
multi-axis indexing, named constants and functions (stdlib/minigrid.bt), action subsets,
``--env`` expressions, and the exports run in real MiniGrid loops without btc."""

from __future__ import annotations

import ctypes
import subprocess
import sys

import export_support as es
import gymnasium as gym
import minigrid  # noqa: F401  (registers the environments)
import numpy as np
import pytest
import torch
from click.testing import CliRunner
from conftest import ROOT, load_script

import btc
from btc.compiler import CompileError, load, load_text, program_text
from btc.compiler.backends import export
from btc.compiler.cli import main
from btc.runtime import expr as ir
from btc.runtime.task import flatten_obs
from btc.runtime.tick import TreePolicy
from btc.runtime.train.torch_ops import torch_ops

PREDICATES = ["front_is_clear", "left_is_clear", "right_is_clear", "goal_on_left", "goal_on_right", "goal_present"]

TASK = """import "std/minigrid.bt"

task grid {{
    env     = gym({env})
    input x = [{calls}]
        as [{names}]
    input d = direction(obs) as [east, south, west, north]
    actions = subset(left = 0, right = 1, forward = 2)
    default = forward
    success = terminated
}}
"""

# Turn towards a goal seen to the side, walk on while the way is clear, else turn right.
HAND_TREE = """
tree hand {
    fallback {
        seq {
            affine(d, w = [0, 0, 0, 0], b = -1)
            constant(a = [1, 0, 0])
        }
        seq {
            affine(x, w = [0, 0, 0, 1, 0, 0], b = -0.5)
            constant(a = [1, 0, 0])
        }
        seq {
            affine(x, w = [0, 0, 0, 0, 1, 0], b = -0.5)
            constant(a = [0, 1, 0])
        }
        seq {
            affine(x, w = [1, 0, 0, 0, 0, 0], b = -0.5)
            constant(a = [0, 0, 1])
        }
        constant(a = [0, 1, 0])
    }
}
"""


def task_text(env='"MiniGrid-Empty-5x5-v0", agent_start_pos = none') -> str:
    return TASK.format(env=env, calls=", ".join(f"{p}(obs)" for p in PREDICATES), names=", ".join(PREDICATES))


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    path = tmp_path_factory.mktemp("mg") / "hand.bt"
    path.write_text(task_text() + HAND_TREE, encoding="utf-8")
    return load(str(path))


def reference(obs) -> tuple:
    """The predicates computed from the full definitions, in Python."""
    o, state = obs["image"][:, :, 0], obs["image"][:, :, 2]
    front = o[3, 5]

    def first_is_goal(cells):
        for c in cells:
            if c != 1:
                return c == 8
        return False

    x = [
        front in (1, 8, 5) or (front == 4 and state[3, 5] != 2),
        o[2, 6] in (1, 8, 4),
        o[4, 6] in (1, 8, 4),
        first_is_goal([o[2, 6], o[1, 6], o[0, 6]]),
        first_is_goal([o[4, 6], o[5, 6], o[6, 6]]),
        bool((o == 8).any()),
    ]
    return np.array(x, dtype=float), np.eye(4)[obs["direction"]]


def observations(env_id: str, episodes: int = 3, steps: int = 40, seed: int = 0, **kwargs):
    """Raw observations of episodes with random actions."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    try:
        for e in range(episodes):
            obs, _ = env.reset(seed=seed + e)
            for _ in range(steps):
                yield obs
                obs, _, terminated, truncated, _ = env.step(int(rng.integers(0, 6)))
                if terminated or truncated:
                    obs, _ = env.reset()
    finally:
        env.close()


# ---- the language -------------------------------------------------------------------


def test_stdlib_predicates_match_their_definitions(hand):
    task = hand.task
    assert task.obs_fields[0].key == "direction" and task.obs_fields[1].shape == (7, 7, 3)
    for env_id in ("MiniGrid-Empty-Random-5x5-v0", "MiniGrid-SimpleCrossingS9N1-v0", "MiniGrid-DoorKey-5x5-v0"):
        for obs in observations(env_id):
            values = task.input_values(flatten_obs(task.obs_fields, obs))
            x, d = reference(obs)
            np.testing.assert_array_equal(values["x"], x)
            np.testing.assert_array_equal(values["d"], d)


def test_soft_and_tick_semantics_agree_on_the_new_expressions(hand):
    task = hand.task
    batch = np.stack([flatten_obs(task.obs_fields, o) for o in observations("MiniGrid-SimpleCrossingS9N1-v0", 2, 30)])
    hard = task.input_values(batch)
    soft = task.input_values(torch.as_tensor(batch), torch_ops())
    for name in hard:
        np.testing.assert_array_equal(soft[name].numpy(), hard[name])
    # every comparison, any / all and subscripts with slices, on random integer grids
    rng = np.random.default_rng(1)
    grid = ir.Ref((4, 5, 3), "g", "obs")
    values = rng.integers(0, 4, size=(64, 4, 5, 3)).astype(np.float64)
    values[0] = 0  # all-zero and all-nonzero grids for any / all
    values[1] = 2
    layer = ir.Subscript((4, 5), grid, ((0, 4), (0, 5), 0))
    cell = ir.Subscript((), grid, (1, 2, 0))
    exprs = [ir.BinOp((4, 5), op, layer, cell) for op in ir.COMPARISONS]
    exprs += [ir.Call((), fn, (e,)) for fn in ir.REDUCTIONS for e in (grid, layer, exprs[0])]
    exprs += [ir.Subscript((2, 3), grid, ((1, 3), 4)), ir.Reshape((60,), grid)]
    for e in exprs:
        numpy_value = ir.evaluate(e, {"g": values})
        torch_value = ir.evaluate(e, {"g": torch.as_tensor(values)}, torch_ops())
        np.testing.assert_array_equal(torch_value.numpy(), numpy_value)


def test_the_soft_model_of_the_hand_tree_is_the_interpreter_on_real_states(hand):
    from btc.runtime.train.soft import SoftGraph, graph_from_tree

    task, root = hand.task, hand.trees[0].root
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        graph = graph_from_tree(root)
        model = SoftGraph(graph, task, temperature=1e-9, dtype=torch.float64)
        batch = np.stack([flatten_obs(task.obs_fields, o) for o in observations("MiniGrid-SimpleCrossingS9N1-v0", 3, 40)])
        with torch.no_grad():
            soft = model(task.input_values(torch.as_tensor(batch), torch_ops()), {}).numpy()
    finally:
        torch.set_default_dtype(old)
    policy = TreePolicy(task, root)
    hard = np.stack([policy.value(obs) for obs in batch])
    np.testing.assert_allclose(soft, hard, atol=1e-9)
    assert len(set(task.action.to_env(hard).tolist())) >= 2  # the conditions did decide


def test_a_users_own_predicate_needs_no_python():
    program = load_text(
        """import "std/minigrid.bt"

const locked = door_locked

# The agent faces a locked door.
function facing_locked_door(obs) {
    let o = obs["image"]
    return (o[3, 5, 0] == door) * (o[3, 5, 2] == locked)
}

task doorkey {
    env     = gym("MiniGrid-DoorKey-5x5-v0")
    input x = [front_is(obs, door), front_is(obs, key), facing_locked_door(obs), all(obs["image"][2:5, 4:7, 0] != wall)]
        as [front_is_door, front_is_key, facing_locked_door, no_wall_near]
    actions = subset(left = 0, right = 1, forward = 2, pickup = 3, toggle = 5)
}
"""
    )
    task = program.task
    assert task.action.n == 5 and task.action.env_actions == (0, 1, 2, 3, 5)
    seen = set()
    for obs in observations("MiniGrid-DoorKey-5x5-v0", 6, 60):
        x = task.input_values(flatten_obs(task.obs_fields, obs))["x"]
        img = obs["image"]
        expected = [img[3, 5, 0] == 4, img[3, 5, 0] == 5, img[3, 5, 0] == 4 and img[3, 5, 2] == 2, (img[2:5, 4:7, 0] != 2).all()]
        np.testing.assert_array_equal(x, np.array(expected, dtype=float))
        seen.add(tuple(x))
    assert len(seen) > 2  # the predicates did vary
    assert "const locked = door_locked" in program.user_node_texts()


def test_action_subset_acts_through_the_environments_actions(hand):
    env = hand.task.make_env()
    try:
        assert env.action_space == gym.spaces.Discrete(3)
        assert env.observation_space.shape == (148,)
        obs, _ = env.reset(seed=0)
        direction = obs[0]
        env.step(0)  # left
        obs, *_ = env.step(0)
        assert obs[0] == (direction - 2) % 4
    finally:
        env.close()


def test_show_and_output_read_the_predicates(hand, tmp_path):
    text = btc.show(hand) if hasattr(btc, "show") else ""
    assert "goal_on_left" in text and "front_is_clear" in text
    out = tmp_path / "copy.bt"
    out.write_text(program_text(hand.task_text, hand.user_node_texts(), hand.trees[0]), encoding="utf-8")
    again = load(str(out))  # self-contained: the std import travels with it
    assert [i.name for i in again.task.inputs] == ["x", "d"]


def test_comparisons_bind_looser_than_arithmetic_and_do_not_chain():
    program = load_text(
        'task t {\n    env = gym("CartPole-v1")\n    input x = [obs[0] + 1 == 2 * obs[1], obs[0] != obs[0], -obs[0] < 0]\n}\n'
    )
    np.testing.assert_array_equal(program.task.input_values(np.array([1.0, 1.0, 0, 0]))["x"], [1.0, 0.0, 1.0])
    with pytest.raises(CompileError, match="unexpected '=='"):
        load_text('task t {\n    env = gym("CartPole-v1")\n    input x = [obs[0] == obs[1] == obs[2]]\n}\n')


def test_constants_fold_and_typed_function_arguments_are_checked():
    program = load_text(
        """const a = 3
const b = a * 2 + 1
function twice(v: vec) { return v * 2 }
task t {
    env     = gym("CartPole-v1")
    input x = twice(obs) + b
}
"""
    )
    assert np.allclose(program.task.input_values(np.ones(4))["x"], 9.0)
    with pytest.raises(CompileError, match="argument 'v' of function 'twice' is vec, but this is real"):
        load_text('function twice(v: vec) { return v * 2 }\ntask t {\n    env = gym("CartPole-v1")\n    input x = twice(obs[0])\n}\n')


# ---- evaluation elsewhere -----------------------------------------------------------


def test_hand_tree_reaches_the_goal_and_evaluates_on_other_instances(hand):
    score = btc.evaluate(hand, episodes=20)
    assert score.success_rate == 1.0 and score.mean > 0.8
    bigger = btc.evaluate(hand, episodes=5, env='gym("MiniGrid-Empty-5x5-v0", size = 8, agent_start_pos = none)')
    assert bigger.env_id == "MiniGrid-Empty-5x5-v0" and bigger.mean_length > score.mean_length
    assert btc.evaluate(hand, episodes=2, env="MiniGrid-Empty-6x6-v0").episodes == 2


def test_cli_eval_env_expression_and_its_located_errors(hand, tmp_path):
    path = tmp_path / "hand.bt"
    path.write_text(task_text() + HAND_TREE, encoding="utf-8")
    runner = CliRunner()
    ok = runner.invoke(main, ["eval", str(path), "-n", "3", "--env", 'gym("MiniGrid-Empty-5x5-v0", size = 6)'])
    assert ok.exit_code == 0, ok.output
    assert "success rate" in ok.output
    bad = runner.invoke(main, ["eval", str(path), "-n", "1", "--env", 'gym("MiniGrid-Empty-5x5-v0", size = 6'])
    assert bad.exit_code == 1
    assert bad.output.startswith("--env:1:4: error: this '(' is never closed: the text ends first")  # an option's value, not a file
    wrong = runner.invoke(main, ["eval", str(path), "-n", "1", "--env", 'gym("CartPole-v1")'])
    assert wrong.exit_code == 1 and wrong.output.startswith("--env:1:1: error: CartPole-v1's observations are")
    assert "^~~~" in wrong.output


# ---- the exports in real MiniGrid loops ----------------------------------------------


def python_export(program, name: str, tmp_path):
    """The Python export of ``program``'s tree, written to ``tmp_path`` and imported."""
    files = export(program, program.trees[0], "python", name=name)
    (tmp_path / f"{name}.py").write_text(files[f"{name}.py"], encoding="utf-8")
    return es.import_module(tmp_path / f"{name}.py")


def c_export_actions(program, name: str, steps: list, tmp_path) -> tuple[dict, list]:
    """The C export of ``program``'s tree (its files), compiled with -Werror, and its
    actions on ``steps``' raw observations (the 7×7×3 view and the direction)."""
    files = export(program, program.trees[0], "c", name=name)
    for file, text in files.items():
        (tmp_path / file).write_text(text, encoding="utf-8")
    lib_path = tmp_path / f"lib{name}.so"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC"]
    subprocess.run(["gcc", *flags, "-o", str(lib_path), str(tmp_path / f"{name}.c"), "-lm"], check=True, capture_output=True)
    lib = ctypes.CDLL(str(lib_path))
    act = getattr(lib, f"{name}_act")
    act.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_ubyte)]
    act.restype = ctypes.c_int
    state = ctypes.create_string_buffer(4096)
    getattr(lib, f"{name}_reset")(state)
    actions = []
    for obs, _ in steps:
        image = np.ascontiguousarray(obs["image"], dtype=np.uint8)
        actions.append(act(state, int(obs["direction"]), image.ctypes.data_as(ctypes.POINTER(ctypes.c_ubyte))))
    return files, actions


def test_python_export_runs_in_a_real_minigrid_loop(hand, tmp_path):
    module = python_export(hand, "mg_policy", tmp_path)
    assert "btc" not in module.__dict__
    policy = module.Policy()
    steps = es.interpreter_actions(hand, "MiniGrid-Empty-5x5-v0", 5, agent_start_pos=None, size=7)
    policy.reset()
    assert [policy.act(obs) for obs, _ in steps] == [a for _, a in steps]


@es.needs_gcc
def test_c_export_runs_in_a_real_minigrid_loop(hand, tmp_path):
    steps = es.interpreter_actions(hand, "MiniGrid-SimpleCrossingS9N1-v0", 4)
    steps += es.interpreter_actions(hand, "MiniGrid-Empty-5x5-v0", 4, agent_start_pos=None, size=8)
    files, actions = c_export_actions(hand, "mg", steps, tmp_path)
    assert "int mg_act(mg_state *s, int direction, const unsigned char *image);" in files["mg.h"]
    assert actions == [a for _, a in steps]


def test_btcpp_export_takes_the_dictionary_observation(hand):
    files = export(hand, hand.trees[0], "btcpp", name="mg")
    header = files["mg_nodes.hpp"]
    assert "void observe(int direction, const unsigned char *image)" in header
    assert "static constexpr int env_action[N_ACTIONS] = { 0, 1, 2 };" in header
    assert "affine" in files["mg.xml"].lower()


@pytest.mark.slow
def test_synth_minigrid_empty_reaches_the_goal(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "btc",
            "synth",
            "examples/minigrid_empty.bt",
            "--search",
            "20000",
            "--finetune",
            "5000",
            "-o",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "hard tree" in result.stdout
    score = btc.evaluate(str(tmp_path / "minigrid_empty.bt"), episodes=50)
    assert score.success_rate is not None and score.success_rate > 0.9
    # trained on 5 x 5 only; the heading lets the same tree reach the goal of a larger room
    bigger = btc.evaluate(
        str(tmp_path / "minigrid_empty.bt"), episodes=50, env='gym("MiniGrid-Empty-5x5-v0", size = 16, agent_start_pos = none)'
    )
    assert bigger.success_rate is not None and bigger.success_rate > 0.9


BTCPP_DRIVER = """#include <behaviortree_cpp/bt_factory.h>
#include <cstdio>
#include "mg_nodes.hpp"

int main(int argc, char** argv)
{
    if (argc != 3) return 2;
    BT::BehaviorTreeFactory factory;
    mg::Context ctx;
    mg::registerNodes(factory, ctx);
    auto tree = factory.createTreeFromFile(argv[1]);
    std::FILE* in = std::fopen(argv[2], "rb");
    if (!in) return 3;
    int first = 0, direction = 0;
    unsigned char image[147];
    while (std::fread(&first, sizeof first, 1, in) == 1) {
        if (std::fread(&direction, sizeof direction, 1, in) != 1 || std::fread(image, 1, 147, in) != 147) return 4;
        if (first) ctx.reset();
        ctx.observe(direction, image);
        tree.tickOnce();
        std::printf("%d\\n", ctx.action());
    }
    return 0;
}
"""


@pytest.mark.slow
@es.needs_btcpp
def test_btcpp_export_runs_in_a_real_minigrid_loop(hand, tmp_path):
    prefix = es.BTCPP_PREFIX
    assert prefix is not None  # needs_btcpp
    for name, text in export(hand, hand.trees[0], "btcpp", name="mg").items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    (tmp_path / "driver.cpp").write_text(BTCPP_DRIVER, encoding="utf-8")
    exe = tmp_path / "driver"
    cmd = [
        "g++",
        "-std=c++17",
        "-O0",
        "-Wall",
        "-Wextra",
        "-Werror",
        f"-I{prefix / 'include'}",
        f"-I{tmp_path}",
        str(tmp_path / "driver.cpp"),
    ]
    cmd += [f"-L{prefix / 'lib'}", "-lbehaviortree_cpp", f"-Wl,-rpath,{prefix / 'lib'}", "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True)
    steps = es.interpreter_actions(hand, "MiniGrid-SimpleCrossingS9N1-v0", 3)
    data = bytearray()
    previous = None
    for obs, _ in steps:
        first = previous is None  # the hand tree keeps no history: one reset is enough
        previous = obs
        data += np.array([int(first), int(obs["direction"])], dtype=np.int32).tobytes()
        data += np.ascontiguousarray(obs["image"], dtype=np.uint8).tobytes()
    (tmp_path / "steps.bin").write_bytes(bytes(data))
    out = subprocess.run([str(exe), str(tmp_path / "mg.xml"), str(tmp_path / "steps.bin")], check=True, capture_output=True, text=True)
    assert [int(a) for a in out.stdout.split()] == [a for _, a in steps]


# ---- the generalisation benchmark (benchmarks/minigrid.py) ---------------------------

HAND_FILE = ROOT / "examples" / "minigrid_hand.bt"


def minigrid_benchmark():
    return load_script("minigrid", "minigrid_benchmark")


def test_minigrid_benchmark_renders_a_tiny_result_and_the_docs_table_is_the_result_file():
    bench = minigrid_benchmark()
    cell = lambda returns: dict(returns=returns, episodes=len(returns))  # noqa: E731
    data = {
        "machine": "a test machine",
        "date": "2026-12-15",
        "rows": [
            dict(
                method="ours",
                tree="empty",
                seed=0,
                env_steps=1000,
                train_s=1.0,
                nodes=3,
                cells={"empty-5": cell([0.9, 0.0]), "empty-100": cell([0.5])},
            ),
            dict(method="hand", tree="hand", seed=0, cells={"empty-5": cell([1.0, 1.0]), "lava-N9S1": cell([0.0])}),
            dict(
                method="ppo_abs",
                tree="empty",
                seed=0,
                budget=1000,
                env_steps=2048,
                train_s=2.0,
                sb3="2.9.2",
                torch="2.13.0",
                date="2026-12-15",
                cells={"empty-5": cell([1.0, 0.0]), "empty-6": cell([0.5])},
            ),
        ],
        "optimum": {"empty-5": {"mean": 0.96875, "episodes": 2}},
    }
    table = bench.render(data)
    assert (
        "| Empty | 5×5* | 0.45 ± 0.45 (0.500) | 2 (1) | 1.00 ± 0.00 (1.000) | 0.969 |  | 0.50 ± 0.50 (0.500); 2 (1) "
        "| 0.94 ± 0.03 (1.000) | 0.81 ± 0.18 (0.992) | 0.75 ± 0.23 (0.974) |" in table
    )
    assert "| Empty | 6×6 |  |  |  |  |  | 0.50 ± 0.00 (1.000); 1 (1) | 0.95 ± 0.03 (1.000) |" in table  # a baseline's cell alone
    assert "| Empty | 100×100 | 0.50 ± 0.00 (1.000) | 1 (1) |  |  |  |  |" in table
    assert "- ppo_abs, empty, seed 0: 2,048 steps (budget 1,000), 2 s" in table
    assert "PPO and PPO-abs: stable-baselines3 2.9.2, torch 2.13.0, 2026-12-15" in table
    assert "| LavaCrossing | N9S1 |  |  | 0.00 ± 0.00 (0.000) |  |  |  | 0.68 ± 0.31 (0.757)" in table
    assert "Crossing | N9S2" not in table  # cells nobody scored are left out
    assert {c.label for c in bench.select(["lava", "empty-16"])} == {"lava-N9S1", "lava-N9S2", "lava-N9S3", "lava-N11S5", "empty-16"}
    result = ROOT / "benchmarks" / "results" / "minigrid.json"
    if result.exists():
        import json

        docs = (ROOT / "docs" / "minigrid.md").read_text(encoding="utf-8")
        assert bench.render(json.loads(result.read_text())) in docs, (
            "re-render: python benchmarks/minigrid.py --render benchmarks/results/minigrid.json"
        )
        readme = (ROOT / "README.md").read_text(encoding="utf-8")
        assert bench.render(json.loads(result.read_text()), trees=False) in readme, (
            "re-render: python benchmarks/minigrid.py --render benchmarks/results/minigrid.json --table-only"
        )


def test_the_optimum_is_the_fewest_steps_to_the_goal():
    """Empty 5×5 from its fixed start, (1, 1) facing east, goal at (3, 3): forward, forward,
    right, forward, forward — 5 steps of at most 100; the tree that walks there scores it."""
    bench = minigrid_benchmark()
    fixed = next(c for c in bench.CELLS if c.label == "empty-fixed-5")
    assert bench.optimal_return(fixed, 0) == 1 - 0.9 * 5 / 100
    crossing = next(c for c in bench.CELLS if c.label == "crossing-N9S1")
    hand = btc.evaluate(str(HAND_FILE), episodes=5, env=crossing.env)
    assert all(h <= bench.optimal_return(crossing, i) + 1e-12 for i, h in enumerate(hand.returns))


@pytest.fixture
def one_torch_thread():
    """The baselines' nets are tiny: one torch thread is faster, and far faster on a busy
    machine (the benchmark's runs set OMP_NUM_THREADS=1)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_the_ppo_baselines_train_on_the_examples_instance_and_score_a_cell(one_torch_thread):
    """Both baselines (a tiny run: 256 steps in rollouts of 128; the benchmark uses SB3's
    defaults and the example's budget) act through the task's left/right/forward, see the
    raw 7×7×3 view (ppo) or exactly the tree's input vector (ppo_abs), and are scored by
    the trees' protocol; lock-step play gives each episode what playing it alone gives."""
    pytest.importorskip("stable_baselines3")  # the baselines extra (in dev)
    bench = minigrid_benchmark()
    program = btc.load(ROOT / "examples" / "minigrid_empty.bt")
    assert program.task is not None
    raw_env = gym.make("MiniGrid-Empty-5x5-v0", agent_start_pos=None)
    cell = next(c for c in bench.CELLS if c.label == "empty-6")
    for method in ("ppo", "ppo_abs"):
        env = bench.baseline_env(method, program, program.task.env_id, dict(program.task.env_kwargs))
        assert env.action_space == gym.spaces.Discrete(3)
        obs, _ = env.reset(seed=3)
        raw, _ = raw_env.reset(seed=3)
        want = raw["image"] if method == "ppo" else btc.input_vector(program, raw).astype(np.float32)
        assert np.array_equal(obs, want)
        for action in (2, 0, 2, 1):  # the task's forward, left, forward, right: the environment's 2, 0, 2, 1
            obs, *_ = env.step(action)
            raw, *_ = raw_env.step(action)
        assert np.array_equal(obs, raw["image"] if method == "ppo" else btc.input_vector(program, raw).astype(np.float32))
        trained = bench.train_baseline(method, "empty", 0, steps=256, n_steps=128, n_epochs=2)
        row = trained["row"]
        assert (row["budget"], row["env_steps"], row["settings"]) == (256, 256, {"n_steps": 128, "n_epochs": 2})
        assert row["policy"] == ("CnnPolicy" if method == "ppo" else "MlpPolicy") and row["sb3"]
        run = bench.baseline_runner(trained["model"], method, trained["program"], cell)
        scored = bench.score_cell(None, cell, 4, None, run)
        assert scored["episodes"] == 4 and scored["cell"] == "empty-6"
        alone = [run(1, i) for i in range(4)]
        assert scored["returns"] == [round(r[0][0], 4) for r in alone]
        played_out = bench.baseline_runner(trained["model"], method, trained["program"], cell, loops=False)(4, 0)
        assert run(4, 0) == played_out  # ending a loop early gives what playing it out gives
    assert program.synth.total_steps == 25_000  # the budget the benchmark gives both: the synth block's


@pytest.mark.slow
def test_the_benchmark_runs_a_baseline_end_to_end(tmp_path, one_torch_thread):
    """``--methods ppo_abs`` with the example's own budget, one cell, into a result file
    that renders; ``--merge`` adds its rows to another file."""
    pytest.importorskip("stable_baselines3")  # the baselines extra (in dev)
    import json

    bench = minigrid_benchmark()
    out = tmp_path / "ppo.json"
    bench.main(["--methods", "ppo_abs", "--cells", "empty-5", "--seeds", "1", "--episodes", "5", "--out", str(out)])
    data = json.loads(out.read_text())
    (row,) = data["rows"]
    assert (row["method"], row["tree"], row["budget"], row["cells"]["empty-5"]["episodes"]) == ("ppo_abs", "empty", 25_000, 5)
    assert row["env_steps"] >= 25_000 and "machine" not in data  # the caption's machine is the trees' rows'
    merged = tmp_path / "all.json"
    merged.write_text(json.dumps({"machine": "m", "date": "d", "rows": []}))
    bench.main(["--merge", str(out), "--out", str(merged)])
    assert json.loads(merged.read_text())["rows"] == [row]
    assert "| Empty | 5×5* |  |  |  |  |  | " in bench.render(json.loads(merged.read_text()))


@pytest.mark.slow
def test_the_hand_written_tree_solves_empty_16x16_and_the_crossings():
    fixed = btc.evaluate(str(HAND_FILE), episodes=5, env='gym("MiniGrid-Empty-16x16-v0")')
    assert fixed.success_rate == 1.0 and fixed.mean > 0.95
    anywhere = btc.evaluate(str(HAND_FILE), episodes=50, env='gym("MiniGrid-Empty-5x5-v0", size = 16, agent_start_pos = none)')
    assert anywhere.success_rate == 1.0 and anywhere.mean > 0.9
    for env in ('gym("MiniGrid-SimpleCrossingS11N5-v0")', 'gym("MiniGrid-LavaCrossingS9N3-v0")'):
        score = btc.evaluate(str(HAND_FILE), episodes=20, env=env)
        assert min(score.returns) > 0, env  # every episode reached the goal (lava ends one with 0)


# ---- cycles: an episode that comes back to a state is played out without the simulator


CYCLE_TREES = {
    "spin": "constant(a = [0, 1, 0])",
    "wall_follow": "fallback { seq { affine(x, w = [1, 0, 0, 0, 0, 0], b = -0.5)  constant(a = [0, 0, 1]) }  constant(a = [0, 1, 0]) }",
}


def cycle_program(env: str, tree: str, actions: str = "subset(left = 0, right = 1, forward = 2)"):
    text = task_text(env).replace("    actions = subset(left = 0, right = 1, forward = 2)\n", f"    actions = {actions}\n")
    text = text.replace("    success = terminated\n", '    success = terminated\n    report  heading = obs["direction"]\n')
    return load_text(text + f"\ntree t {{\n    {tree}\n}}\n", "cycles.bt")


@pytest.mark.parametrize("tree", sorted(CYCLE_TREES))
@pytest.mark.parametrize("env", ['"MiniGrid-SimpleCrossingS9N1-v0"', '"MiniGrid-Empty-5x5-v0", size = 30'])
def test_a_cycle_is_played_out_to_the_episodes_own_score(tree, env):
    """Returns, lengths, successes and reports as played step by step, batched or not; the
    steps simulated are fewer where an episode loops (a tree turning in place stops after
    two turns around; the wall follower walks the 30×30 room's edge to its goal)."""
    from btc.runtime.batch import run_batch
    from btc.runtime.evaluate import run_episodes

    p = cycle_program(env, CYCLE_TREES[tree])
    root = p.trees[0].root
    played = run_episodes(TreePolicy(p.task, root), p.task, 12, seed=0, batch=False, cycles=False)
    for short in (run_episodes(TreePolicy(p.task, root), p.task, 12, seed=0, batch=False), run_batch(p.task, root, 12, seed=0, width=5)[0]):
        assert (short.returns, short.lengths, short.success_rate, short.metrics) == (
            played.returns,
            played.lengths,
            played.success_rate,
            played.metrics,
        )
        assert played.steps == sum(played.lengths) and sum(short.skipped) == played.steps - short.steps
        assert short.steps < played.steps or played.success_rate == 1.0  # every failing episode here loops
    if tree == "spin":
        assert short.steps == 12 * 8 and played.steps == 12 * played.lengths[0]


def random_tree(rng, rules: int, actions: int) -> str:
    """A decision list over the predicates with random conditions and actions."""

    def one_hot() -> str:
        k = rng.integers(actions)
        return ", ".join(str(int(i == k)) for i in range(actions))

    seqs = []
    for _ in range(rules):
        w = ", ".join(f"{v:.2f}" for v in rng.normal(0, 1, 6))
        seqs.append(f"seq {{ affine(x, w = [{w}], b = {rng.normal(0, 0.5):.2f})  constant(a = [{one_hot()}]) }}")
    last = one_hot()
    return "fallback { " + "  ".join(seqs) + f"  constant(a = [{last}]) }}"


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(
    "env, actions",
    [
        ('"MiniGrid-DoorKey-5x5-v0"', "left, right, forward, pickup, drop, toggle, done"),
        ('"MiniGrid-Dynamic-Obstacles-5x5-v0"', "left, right, forward"),
    ],
)
def test_cycles_with_doors_keys_and_moving_obstacles_are_only_ended_when_the_whole_state_repeats(seed, env, actions):
    """All seven actions: picking up, dropping and toggling change the grid and what the
    agent carries, and Dynamic-Obstacles moves its obstacles at random every step, so a
    cell and heading seen again is not yet a cycle."""
    from btc.runtime.batch import run_batch
    from btc.runtime.evaluate import run_episodes

    rng = np.random.default_rng(seed)
    p = cycle_program(env, random_tree(rng, 4, actions.count(",") + 1), actions=f"[{actions}]")
    root = p.trees[0].root
    played = run_episodes(TreePolicy(p.task, root), p.task, 10, seed=seed, batch=False, cycles=False)
    short = run_batch(p.task, root, 10, seed=seed, width=4)[0]
    assert (short.returns, short.lengths, short.metrics) == (played.returns, played.lengths, played.metrics)


def test_a_door_opened_and_closed_on_every_tick_is_a_cycle_of_two_states(monkeypatch):
    """Facing the door with its key, the tree toggles it open and shut: the same cell and
    heading on every tick, two whole states in turn; ended when the first comes back."""
    from btc.runtime.batch import run_batch
    from btc.runtime.evaluate import run_episodes

    text = """import "std/minigrid.bt"

task doorkey {
    env     = gym("MiniGrid-DoorKey-5x5-v0")
    input x = [front_is(obs, door), front_is(obs, key), front_is_clear(obs)] as [door_ahead, key_ahead, clear]
    actions = [left, right, forward, pickup, drop, toggle, done]
    default = right
    success = terminated
    report  heading = obs["direction"]
}

tree t {
    fallback {
        seq { affine(x, w = [1, 0, 0], b = -0.5)  constant(a = [0, 0, 0, 0, 0, 1, 0]) }
        seq { affine(x, w = [0, 1, 0], b = -0.5)  constant(a = [0, 0, 0, 1, 0, 0, 0]) }
        seq { affine(x, w = [0, 0, 1], b = -0.5)  constant(a = [0, 0, 1, 0, 0, 0, 0]) }
        constant(a = [0, 1, 0, 0, 0, 0, 0])
    }
}
"""
    from btc.runtime import cycles

    ended = []  # per cycle ended: (whole states seen at the probe's key, the cycle's period)
    real = cycles.CycleWatch._ending
    monkeypatch.setattr(
        cycles.CycleWatch, "_ending", lambda self, cycle: ended.append((len(self.probe.states), len(cycle))) or real(self, cycle)
    )
    p = load_text(text, "doorkey.bt")
    root = p.trees[0].root
    played = run_episodes(TreePolicy(p.task, root), p.task, 20, seed=0, batch=False, cycles=False)
    short = run_batch(p.task, root, 20, seed=0, width=6)[0]
    assert (short.returns, short.lengths, short.metrics) == (played.returns, played.lengths, played.metrics)
    assert (2, 2) in ended and sum(short.skipped) > 0


def test_only_environments_whose_whole_state_the_watch_takes_are_watched():
    """BabyAI's instructions keep their progress outside the grid; CartPole has no grid."""
    from btc.runtime.cycles import watchable

    for env_id, watched in (("MiniGrid-DoorKey-5x5-v0", True), ("BabyAI-GoToRedBall-v0", False), ("CartPole-v1", False)):
        env = gym.make(env_id)
        env.reset(seed=0)
        assert watchable(env) is watched, env_id
        env.close()


def test_pruning_counts_the_same_nodes_and_ticks_with_cycles_played_out():
    """A played-out cycle adds ticks but no node that had not run: pruning drops the same."""
    from btc.runtime.batch import run_batch
    from btc.runtime.evaluate import run_episodes
    from btc.runtime.train.prune import CountingPolicy

    tree = (
        "fallback { seq { affine(x, w = [1, 0, 0, 0, 0, 0], b = -0.5)  constant(a = [0, 0, 1]) }"
        "  seq { affine(x, w = [0, 0, 0, 0, 0, 0], b = -1)  constant(a = [1, 0, 0]) }  constant(a = [0, 1, 0]) }"
    )
    p = cycle_program('"MiniGrid-SimpleCrossingS9N1-v0"', tree)
    root = p.trees[0].root
    played, short = CountingPolicy(p.task, root), CountingPolicy(p.task, root)
    score = run_episodes(played, p.task, 12, seed=0, cycles=False)
    assert sum(run_episodes(short, p.task, 12, seed=0).skipped) > 0
    _, batched = run_batch(p.task, root, 12, seed=0, width=5, count=True)
    assert set(played.counts) == set(short.counts) and short.counts == batched.counts
    assert played.ticks == short.ticks == batched.ticks == sum(score.lengths)
    assert sum(short.counts.values()) < sum(played.counts.values())


CARTPOLE = """task t {
    env     = gym("CartPole-v1")
    input x = obs
}
grammar {
    BT  := Act
    Act := constant()
}
"""

ARRAYS = """import "std/minigrid.bt"

# sum and mean of a matrix or an image read every element (row-major), as of a vector.
task walls {
    env     = gym("MiniGrid-SimpleCrossingS9N1-v0")
    input x = [sum(obs["image"][:, :, 0] == wall) / 49, mean(obs["image"][2:5, 4:7, 0]), sum(obs["image"] > 1),
               obs["direction"] == 0]
        as [wall_share, near_mean, above_one, east]
    actions = subset(left = 0, right = 1, forward = 2)
    default = forward
}

tree walls {
    fallback {
        seq {
            affine(x, w = [1, 0, 0, 0], b = -0.25)
            constant(a = [1, 0, 0])
        }
        seq {
            affine(x, w = [0, 1, -0.01, 1], b = -1.8)
            constant(a = [0, 1, 0])
        }
        constant(a = [0, 0, 1])
    }
}
"""


def test_sum_and_mean_read_every_element_of_a_matrix_or_an_image():
    """Found writing a pixel task (CarRacing, `mean(obs[60:84, 40:56, 1])`): sum and mean
    took vectors only.  The soft semantics computes the interpreter's values."""
    task = load_text(ARRAYS).task
    seen = set()
    for obs in observations("MiniGrid-SimpleCrossingS9N1-v0", 3, 40):
        flat = flatten_obs(task.obs_fields, obs)
        x = task.input_values(flat)["x"]
        img = obs["image"].astype(float)
        expected = [np.sum(img[:, :, 0] == 2) / 49, np.mean(img[2:5, 4:7, 0]), np.sum(img > 1), obs["direction"] == 0]
        np.testing.assert_array_equal(x, np.array(expected, dtype=float))
        soft = task.input_values(torch.as_tensor(flat[None], dtype=torch.float64), torch_ops())["x"]
        np.testing.assert_allclose(soft.numpy()[0], x, rtol=1e-6)
        seen.add(tuple(x))
    assert len(seen) > 10
    folded = "const c = sum([[1, 2], [3, 4]]) + mean([[1, 2], [3, 5]])\n" + CARTPOLE + "synth {\n    search = c * 4\n}\n"
    assert load_text(folded).synth.search == 51  # a constant's sum and mean fold: (10 + 2.75) · 4
    with pytest.raises(CompileError, match="'norm' needs a vector, not mat"):
        load_text(ARRAYS.replace("mean(obs", "norm(obs", 1))


@es.needs_gcc
def test_sum_and_mean_of_an_image_in_the_c_and_python_exports_match_the_interpreter(tmp_path):
    program = load_text(ARRAYS)
    steps = es.interpreter_actions(program, "MiniGrid-SimpleCrossingS9N1-v0", 3)
    assert len({a for _, a in steps}) > 1  # the image's sums and means steered it
    _, got = c_export_actions(program, "walls", steps, tmp_path)
    assert got == [a for _, a in steps]
    policy = python_export(program, "walls_policy", tmp_path).Policy()
    policy.reset()
    assert [policy.act(obs) for obs, _ in steps] == [a for _, a in steps]
