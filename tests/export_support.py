"""Shared by the export tests: tasks and node definitions that exercise every expression
kind, hypothesis strategies for random trees over them, reference actions from the tick
interpreter, and a C harness that compiles many exported trees into one driver."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from btc.compiler import load_text
from btc.runtime.task import flatten_obs
from btc.runtime.tick import TreePolicy
from btc.runtime.tree import Fallback, Leaf, Sequence, Tree

# Node definitions that between them use every expression kind of runtime/expr.py:
# Const, Ref, Call of every function, BinOp (all four arithmetic operators and @ in all
# four rank cases), Neg, Index, Slice, Subscript, Stack, both History operators, every
# comparison and any / all.
NODES = """
condition affine_(x: vec) {
    param w: vec[len(x)] ~ normal(0, 1)
    param b: real = 0
    return dot(w, x) + b
}

condition every(x: vec) {
    param w: vec[len(x)] ~ normal(0, 1)
    param c: real = 0.5
    let m = [x[0:2], -x[0:2] * c]
    let u = tanh(w * x) + sigmoid(x) - relu(-x) * sign(x) + abs(x) / (1 + exp(-x))
    let r = log(1 + abs(c)) + sqrt(abs(x[1])) + atan2(x[0], c) + min(x[0], c) - max(c, x[1])
    return dot(u, x) - norm(x) + sum(softmax(w)) * mean(x) + clip(x[0], -1, c) + sin(c) * cos(x[0]) + r
        + (m @ x[0:2])[0] + (x[0:2] @ m)[1] + x[0:2] @ (m @ m) @ x[0:2] + w @ x
}

condition compare(x: vec) {
    param c: real = 0
    let g = [x[0:2], -x[0:2]]
    let k = (x[0] <= x[1]) * 0.5 - (g[1, 0] == x[1]) + (x[0] < 0) * (x[1] >= 0) - (x[0] != x[0]) + (x[1] > 0.5)
    return any(g > 0.5) - all(x != 0) + k + any(g[0:2, 1] > 0) + c
}

condition memory(x: vec) {
    param w: vec[len(x)] ~ normal(0, 1)
    param c: real = 0
    return dot(w, integral(x)) * 0.01 + c - prev(x[0])
}

action const_() {
    param a: act = 0
    return a
}

action lin(x: vec) {
    param W: mat[dim(act), len(x)] ~ normal(0, 1)
    param b: act = 0
    return W @ x + b
}

action pid_(s: vec, goal: vec[len(s)]) {
    param kp: mat[dim(act), len(s)] ~ normal(0, 1)
    param ki: mat[dim(act), len(s)] ~ normal(0, 0.1)
    param kd: mat[dim(act), len(s)] ~ normal(0, 1)
    return kp @ (goal - s) + ki @ integral(goal - s) + kd @ (prev(s) - s)
}

action fancy(x: vec) {
    param W: mat[dim(act), len(x)] ~ normal(0, 1)
    param p: vec[2] = 0
    let v = [x[0], x[1]]
    return tanh(W @ x) * 2 + sum(softmax(p) * v) - mean(max(x, 0)) + integral(x[0]) * 0.001
}
"""

TASKS = {
    "cartpole": ('gym("CartPole-v1")', "input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]\n    actions = [left, right]"),
    "acrobot": ('gym("Acrobot-v1")', "input x = [obs[0], obs[1], obs[4] / 4, obs[5] / 9]\n    default = 1"),
    "pendulum": ('gym("Pendulum-v1")', "input s = obs as [cos_theta, sin_theta, theta_dot]"),
    "mountaincar_continuous": ('gym("MountainCarContinuous-v0")', "input x = obs as [position, velocity]"),
}
CONTINUOUS = ("pendulum", "mountaincar_continuous")


def task_text(name: str) -> str:
    env, body = TASKS[name]
    return f"task {name} {{\n    env = {env}\n    {body}\n}}\n"


@functools.cache
def program(name: str):
    return load_text(task_text(name) + NODES, f"{name}.bt")


def load_tree(text: str, path: str):
    """A program with a tree block, for hand-written trees."""
    prog = load_text(text, path)
    return prog, prog.trees[0]


# ---- random trees ----------------------------------------------------------------------

values = st.floats(-3, 3, allow_nan=False, width=64) | st.sampled_from([0.0, -0.0, 1 / 3, 2.5e-7, 1e-300])


def _array(shape):
    n = int(np.prod(shape)) if shape else 1
    return st.lists(values, min_size=n, max_size=n).map(lambda v: np.array(v, dtype=np.float64).reshape(shape))


CONDITIONS = ("affine_", "every", "memory", "compare")
ACTIONS = ("const_", "lin", "pid_", "fancy")


@st.composite
def leaves(draw, task_name: str, kind: str):
    prog = program(task_name)
    task = prog.task
    inp = task.inputs[0]
    from btc.runtime import expr as ir

    ref = ir.Ref(inp.expr.shape, inp.name, "input")
    name = draw(st.sampled_from(CONDITIONS if kind == "condition" else ACTIONS))
    if name == "const_":
        args = {}
    elif name == "pid_":
        args = {"s": ref, "goal": ir.Const(inp.expr.shape, draw(_array(inp.expr.shape)))}
    else:
        args = {"x": ref}
    node = prog.templates[name].instantiate(tuple(e.shape for e in args.values()), task.action)
    return Leaf(node, args, {p.name: draw(_array(p.shape)) for p in node.params})


@st.composite
def subtrees(draw, task_name: str, depth: int):
    if depth <= 1 or draw(st.integers(0, 3)) == 0:
        return draw(leaves(task_name, draw(st.sampled_from(["condition", "condition", "action"]))))
    children = [draw(subtrees(task_name, depth - 1)) for _ in range(draw(st.integers(1, 3)))]
    return draw(st.sampled_from([Sequence, Fallback]))(children)


@st.composite
def trees(draw, task_name: str | None = None):
    task_name = task_name or draw(st.sampled_from(sorted(TASKS)))
    return task_name, Tree(f"r_{task_name}", draw(subtrees(task_name, 4)))


def sample_trees(n: int, seed: int = 0) -> list:
    """``n`` random (task name, tree) pairs drawn by hypothesis, reproducibly, for the
    tests that compile many trees at once (one compiler run for all of them)."""
    out: list = []

    @hypothesis_seed(seed)
    @settings(max_examples=n, database=None, suppress_health_check=list(HealthCheck), deadline=None)
    @given(trees())
    def collect(pair):
        out.append(pair)

    collect()
    return out[:n]


# ---- reference actions -----------------------------------------------------------------


def random_states(task, n: int, seed: int = 0) -> np.ndarray:
    """Observations around the task's typical range, as float32 (what envs give)."""
    rng = np.random.default_rng(seed)
    shape = (n,) + tuple(task.obs_shape)
    return (rng.normal(size=shape) * rng.choice([0.1, 1.0, 3.0], size=shape)).astype(np.float32)


def reference_actions(task, tree, states: np.ndarray, reset_every: int) -> np.ndarray:
    """The tick interpreter's actions on a stream of states, reset every few ticks."""
    policy = TreePolicy(task, tree.root)
    out = []
    with np.errstate(all="ignore"):
        for i, obs in enumerate(states):
            if i % reset_every == 0:
                policy.reset()
            out.append(policy.act(obs))
    return np.asarray(out)


def episode_states(task, tree, episodes: int, seed: int = 0, max_steps: int = 300) -> list:
    """Observations of real episodes run by the tick interpreter (one array per episode)."""
    env = task.make_env()
    policy = TreePolicy(task, tree.root)
    out = []
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            policy.reset()
            seen = []
            for _ in range(max_steps):
                seen.append(np.asarray(obs, dtype=np.float32))
                with np.errstate(all="ignore"):
                    obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                if terminated or truncated:
                    break
            out.append(np.stack(seen))
    finally:
        env.close()
    return out


def assert_acts_as_the_interpreter(task, tree, actions, rtol: float = 1e-5) -> None:
    """``actions(states, reset_every)`` — a backend's actions — agree with the tick
    interpreter on 10k random states (history reset every 200) and on two real episodes."""
    states = random_states(task, 10_000, seed=1)
    assert_same_actions(task, reference_actions(task, tree, states, reset_every=200), actions(states, 200), rtol)
    for episode in episode_states(task, tree, episodes=2, max_steps=200):
        expected = reference_actions(task, tree, episode, reset_every=len(episode))
        assert_same_actions(task, expected, actions(episode, len(episode)), rtol)


def assert_same_actions(task, expected, actual, rtol: float = 1e-5) -> None:
    expected, actual = np.asarray(expected), np.asarray(actual)
    if task.action.discrete:
        mismatch = np.flatnonzero(expected != actual)
        assert mismatch.size == 0, f"{mismatch.size} of {len(expected)} actions differ, first at tick {mismatch[:1]}"
    else:
        np.testing.assert_allclose(actual, expected, rtol=rtol, atol=1e-30, equal_nan=True)


# ---- the Python export -----------------------------------------------------------------


def import_module(path: Path):
    """The module in ``path``, compiled from its text (never from a stale __pycache__:
    the tests rewrite files of one name many times a second)."""
    module = types.ModuleType(path.stem)
    module.__file__ = str(path)
    exec(compile(path.read_text(), str(path), "exec"), module.__dict__)
    return module


def python_actions(module, states: np.ndarray, reset_every: int) -> np.ndarray:
    policy = module.Policy()
    out = []
    with np.errstate(all="ignore"):
        for i, obs in enumerate(states):
            if i % reset_every == 0:
                policy.reset()
            out.append(policy.act(obs))
    return np.asarray(out)


# ---- the C export ----------------------------------------------------------------------

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

_DRIVER_HEAD = """#include <stdio.h>
#include <stdlib.h>
#include <string.h>
"""


def _driver(entries: list) -> str:
    """A program: ``driver NAME STATES OUT N RESET_EVERY`` reads N observations (float32)
    from STATES, ticks tree NAME on them (reset every RESET_EVERY) and writes the actions
    (int32, or ACT_DIM float32 each) to OUT."""
    lines = [_DRIVER_HEAD] + [f'#include "{name}.h"' for name, _ in entries]
    for name, discrete in entries:
        width = f"{name}_OBS_DIM"
        lines.append(f"static void run_{name}(const float *obs, long n, long every, FILE *out) {{")
        lines.append(f"    {name}_state s;")
        lines.append("    for (long i = 0; i < n; ++i) {")
        lines.append(f"        if (i % every == 0) {name}_reset(&s);")
        if discrete:
            lines.append(f"        int a = {name}_act(&s, obs + i * {width});")
            lines.append("        fwrite(&a, sizeof a, 1, out);")
        else:
            lines.append(f"        float a[{name}_ACT_DIM];")
            lines.append(f"        {name}_act(&s, obs + i * {width}, a);")
            lines.append("        fwrite(a, sizeof a[0], " + f"{name}_ACT_DIM, out);")
        lines.append("    }")
        lines.append("}")
    lines.append("int main(int argc, char **argv) {")
    lines.append("    if (argc != 6) return 2;")
    lines.append("    long n = atol(argv[4]), every = atol(argv[5]);")
    lines.append('    FILE *in = fopen(argv[2], "rb"), *out = fopen(argv[3], "wb");')
    lines.append("    if (!in || !out) return 3;")
    lines.append("    float *obs = malloc(sizeof(float) * (size_t)(n > 0 ? n : 1) * 64);")
    lines.append("    size_t got = fread(obs, sizeof(float), (size_t)n * 64, in);")
    lines.append("    (void)got;")
    for name, _ in entries:
        lines.append(f'    if (strcmp(argv[1], "{name}") == 0) run_{name}(obs, n, every, out);')
    lines.append("    free(obs);")
    lines.append("    fclose(in);")
    lines.append("    fclose(out);")
    lines.append("    return 0;")
    lines.append("}")
    return "\n".join(lines) + "\n"


class CDriver:
    """Exported trees compiled, once, into one driver program."""

    def __init__(self, directory: Path, exports: dict, flags=(), sanitize: bool = False):
        """``exports`` maps a name to (task, files) where files is export()'s result."""
        self.directory = directory
        self.tasks = {name: task for name, (task, _) in exports.items()}
        sources = []
        for name, (_, files) in exports.items():
            for fname, text in files.items():
                (directory / fname).write_text(text)
            sources.append(str(directory / f"{name}.c"))
        (directory / "driver.c").write_text(_driver([(n, t.action.discrete) for n, t in self.tasks.items()]))
        self.exe = directory / ("driver_san" if sanitize else "driver")
        extra = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-O0"] if sanitize else ["-O2"]
        cmd = ["gcc", *STRICT, *flags, *extra, "-o", str(self.exe), str(directory / "driver.c"), *sources, "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise AssertionError("gcc failed:\n" + done.stderr[-4000:])

    def actions(self, name: str, states: np.ndarray, reset_every: int) -> np.ndarray:
        task = self.tasks[name]
        states = np.ascontiguousarray(states, dtype=np.float32)
        assert states.shape[1] <= 64
        inp, out = self.directory / f"{name}.in", self.directory / f"{name}.out"
        states.tofile(inp)
        done = subprocess.run([str(self.exe), name, str(inp), str(out), str(len(states)), str(reset_every)], capture_output=True, text=True)
        assert done.returncode == 0, f"driver failed ({done.returncode}):\n{done.stderr[-4000:]}"
        if task.action.discrete:
            return np.fromfile(out, dtype=np.int32)
        return np.fromfile(out, dtype=np.float32).reshape(len(states), task.action.n)


def have_gcc() -> bool:
    try:
        return subprocess.run(["gcc", "--version"], capture_output=True).returncode == 0
    except OSError:
        return False


def btcpp_prefix() -> Path | None:
    """Where BehaviorTree.CPP v4 is installed: BTCPP_PREFIX, or a usual prefix."""
    candidates = [os.environ.get("BTCPP_PREFIX"), "/usr/local", "/usr", *sorted(Path("/opt/ros").glob("*"))]
    for prefix in candidates:
        if prefix and (Path(prefix) / "include/behaviortree_cpp/bt_factory.h").exists():
            return Path(prefix)
    return None


BTCPP_PREFIX = btcpp_prefix()
needs_gcc = pytest.mark.skipif(not have_gcc(), reason="needs gcc")
needs_gxx = pytest.mark.skipif(shutil.which("g++") is None, reason="needs g++")
needs_btcpp = pytest.mark.skipif(BTCPP_PREFIX is None, reason="BehaviorTree.CPP v4 is not installed (set BTCPP_PREFIX)")


# ---- hand-written trees: every kind of task, history included ---------------------------

HAND = {
    "pendulum_pid": task_text("pendulum")
    + """
tree pendulum_pid {
    fallback {
        seq {
            affine(s, w = [1, 0, 0], b = -0.6)
            pid(s, goal = [1, 0, 0], kp = [[-2, -12, -1.5]], ki = [[0, 0.01, 0]], kd = [[0, 0.5, 0.25]])
        }
        seq {
            affine(s, w = [0, 0, 1], b = 0)
            constant(a = [2])
        }
        constant(a = [-2])
    }
}
""",
    "mountaincar_pump": task_text("mountaincar_continuous")
    + """
tree mountaincar_pump {
    fallback {
        seq {
            affine(x, w = [0, 1], b = 0)
            constant(a = [1])
        }
        constant(a = [-1])
    }
}
""",
    "acrobot_linear": task_text("acrobot")
    + """
tree acrobot_linear {
    fallback {
        seq {
            affine(x, w = [0.3, -0.2, 1, 0.5], b = 0.1)
            linear(x, W = [[1, 0, -2, 0.5], [0, 0, 0, 0], [-1, 0.25, 2, -0.5]], b = [0, 0.1, 0])
        }
        seq {
            affine(x, w = [0, 0, 0, 1], b = 0)
        }
    }
}
""",
    # every expression form in reachable nodes, discrete and continuous
    "cartpole_every": task_text("cartpole")
    + NODES
    + """
tree cartpole_every {
    fallback {
        seq {
            every(x, w = [0.5, -0.2, 1, 0.3], c = 0.25)
            memory(x, w = [1, 0, 2, 0], c = 0.1)
            fancy(x, W = [[1, -1, 2, 0.5], [0, 0.3, -2, 1]], p = [0.2, -0.1])
        }
        seq {
            affine_(x, w = [0, 0, 1, 0], b = 0)
            pid_(x, [0, 0, 0, 0], kp = [[1, 0, 1, 0], [0, 1, 0, 1]], ki = [[0, 0, 0.1, 0], [0, 0, -0.1, 0]], kd = [[0, 1, 0, 0], [1, 0, 0, 0]])
        }
        lin(x, W = [[0.2, 0.1, 3, 1], [-0.2, -0.1, -3, -1]], b = [0, 0.01])
    }
}
""",
    "pendulum_every": task_text("pendulum")
    + NODES
    + """
tree pendulum_every {
    fallback {
        seq {
            every(s, w = [0.5, -0.2, 1], c = -0.75)
            fancy(s, W = [[1, -1, 0.5]], p = [0.2, -0.1])
        }
        seq {
            memory(s, w = [0.1, 0, 0.2], c = 0.3)
            pid_(s, [1, 0, 0], kp = [[1, 0.5, 1]], ki = [[0, 0.1, 0]], kd = [[0, 1, 0]])
        }
    }
}
""",
    # no tick runs an action: always the default
    "condition_only": task_text("mountaincar_continuous")
    + """
tree condition_only {
    affine(x, w = [1, 0], b = 0)
}
""",
}


@functools.cache
def hand_trees() -> dict:
    """name -> (program, tree): the example hand tree and the ones above."""
    root = Path(__file__).resolve().parent.parent
    out = {"cartpole_hand": load_tree((root / "examples" / "cartpole_hand.bt").read_text(), "cartpole_hand.bt")}
    for name, text in HAND.items():
        out[name] = load_tree(text, f"{name}.bt")
    return out


# ---- trees that call skills --------------------------------------------------------------

# Two skills trained for a few steps (enough to move the weights and the normaliser off
# their initial values): swing an mlp(8, 8) on the observation, spin an mlp(4) on a real.
# The tree calls them in a task input, in a mix, in another node and in a history
# feature: each one's weights must be written once.
SKILL_TREE = """
skill swing {
    env     = gym("Pendulum-v1")
    input x = obs
    reward  = reward
    policy  = mlp(8, 8)
    steps   = 64
}

skill spin {
    env     = gym("Pendulum-v1")
    input v = obs[2]
    reward  = obs[2] * 0.1 - 0.001 * sum(act * act)
    policy  = mlp(4)
    steps   = 64
    seed    = 1
}

task pendulum {
    env     = gym("Pendulum-v1")
    input s = obs as [cos_theta, sin_theta, theta_dot]
    input a = 2 * swing(obs)
}

action half(s: vec) {
    return 0.5 * swing(s) + 0.01 * integral(spin(s[2]))
}

tree skilled {
    fallback {
        seq {
            affine(s, w = [0, 0, 1], b = 0)
            mix([swing(s), spin(s[2])], logits = [0.5, -0.25])
        }
        seq {
            affine(s, w = [1, 0, 0], b = 0)
            linear(a, W = [[0.5]], b = [0])
        }
        half(s)
    }
}
"""
SKILL_RTOL = 1e-9  # a skill's MLP in C is plain loops: only its sums' order may differ from numpy's


def trained_skill_tree(folder: Path):
    """SKILL_TREE's program and tree, its skills trained into ``folder``/skills."""
    import btc

    path = folder / "skilled.bt"
    path.write_text(SKILL_TREE)
    btc.train_skills(path)
    prog = btc.load(path)
    return prog, prog.trees[0]


def handmade_skill_tree():
    """A tree (named ``skills``) that mixes two skills whose weights are a few short
    decimals, for golden files: swing an mlp(2) on the observation, spin a linear policy
    on a real."""
    from btc.runtime import expr as ir
    from btc.runtime.skills import SkillNet

    prog = load_text(task_text("pendulum"), "skills.bt")
    bounds = (np.array([-2.0]), np.array([2.0]))
    swing_layers = ((np.array([[1.0, -0.5, 0.25], [0.0, 2.0, -1.0]]), np.array([0.1, -0.1])), (np.array([[1.5, -3.0]]), np.array([0.2])))
    swing = SkillNet((3,), np.array([0.5, 0.0, -1.0]), np.array([1.0, 0.25, 4.0]), swing_layers, *bounds)
    spin = SkillNet((), np.array([0.0]), np.array([16.0]), ((np.array([[2.0]]), np.array([-0.5])),), *bounds)
    s = ir.Ref((3,), "s", "input")
    p = ir.Stack((2, 1), (ir.Skill((1,), "swing", s, swing), ir.Skill((1,), "spin", ir.Index((), s, 2), spin)))
    mix = prog.templates["mix"].instantiate(((2, 1),), prog.task.action)
    return prog, Tree("skills", Leaf(mix, {"p": p}, {"logits": np.array([0.5, -0.25])}))


def interpreter_actions(program, env_id: str, episodes: int, **kwargs):
    """(raw observation, environment action) of the tick interpreter's episodes of
    ``env_id``: the observations as gymnasium gives them, for the exports to take."""
    task = program.task
    policy = TreePolicy(task, program.trees[0].root)
    env = gym.make(env_id, **kwargs)
    out = []
    try:
        for e in range(episodes):
            obs, _ = env.reset(seed=e)
            policy.reset()
            done = False
            while not done:
                action = task.action.env_action(policy.act(flatten_obs(task.obs_fields, obs)))
                out.append((obs, action))
                obs, _, terminated, truncated, _ = env.step(action)
                done = terminated or truncated
    finally:
        env.close()
    return out
