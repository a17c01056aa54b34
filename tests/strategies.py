"""Hypothesis strategies for random trees, built directly as IR from a task's nodes."""

import numpy as np
from hypothesis import strategies as st

from btc.compiler import load_text
from btc.runtime import expr as ir
from btc.runtime.tree import Fallback, Leaf, Sequence, Tree

TASKS = {
    "cartpole": """task cartpole {
    env     = gym("CartPole-v1")
    input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]
    actions = [left, right]
}
""",
    "pendulum": """task pendulum {
    env     = gym("Pendulum-v1")
    input s = obs as [cos_theta, sin_theta, theta_dot]
}
""",
}

_programs = {}


def program(name):
    if name not in _programs:
        _programs[name] = load_text(TASKS[name], f"{name}.bt")
    return _programs[name]


floats = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e6, max_value=1e6) | st.sampled_from(
    [0.0, -0.0, 5e-324, 1e-300, 0.1, 1 / 3]
)


def _array(shape):
    n = int(np.prod(shape)) if shape else 1
    return st.lists(floats, min_size=n, max_size=n).map(lambda v: np.array(v, dtype=np.float64).reshape(shape))


@st.composite
def leaves(draw, task_name, kind):
    prog = program(task_name)
    task = prog.task
    inp = task.inputs[0]
    ref = ir.Ref(inp.expr.shape, inp.name, "input")
    if kind == "condition":
        name = "affine"
    else:
        name = draw(st.sampled_from(["constant", "linear", "pid"] if task_name == "pendulum" else ["constant", "linear"]))
    template = prog.templates[name]
    if name == "constant":
        args = {}
    elif name == "pid":
        goal = draw(_array(inp.expr.shape))
        args = {"s": ref, "goal": ir.Const(inp.expr.shape, goal)}
    else:
        args = {"x": ref}
    node = template.instantiate(tuple(e.shape for e in args.values()), task.action)
    params = {p.name: draw(_array(p.shape)) for p in node.params}
    return Leaf(node, args, params)


@st.composite
def subtrees(draw, task_name, depth):
    if depth <= 1 or draw(st.integers(0, 3)) == 0:
        return draw(leaves(task_name, draw(st.sampled_from(["condition", "action"]))))
    n = draw(st.integers(1, 3))
    children = [draw(subtrees(task_name, depth - 1)) for _ in range(n)]
    return draw(st.sampled_from([Sequence, Fallback]))(children)


@st.composite
def trees(draw, task_name=None, max_depth=4):
    task_name = task_name or draw(st.sampled_from(sorted(TASKS)))
    return task_name, Tree(task_name, draw(subtrees(task_name, max_depth)))
