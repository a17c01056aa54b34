"""The Python backend: one standalone module (numpy only) with ``class Policy``.

Each op is written with exactly the numpy calls the tick interpreter's evaluator makes
(runtime/expr.py), so the module's actions are bit-identical to the interpreter's.  A
skill's weights are module constants and its policy a function, ``skill_NAME(x)``, once
per module however many call sites call it."""

from __future__ import annotations

import keyword
import sys

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.task import keyed

from .._format import py_float
from .._source import CompileError
from ._ops import Act, Cond, Lowered, SkillWeights, lower_tree, size
from ._templates import indent, render

IMPORTED = frozenset({"numpy", "gymnasium"})  # what the generated module imports, besides the standard library


def check_name(name: str) -> None:
    if not name.isidentifier() or keyword.iskeyword(name):
        raise CompileError(None, f"'{name}' cannot name a Python module (it is not an identifier, or is a keyword); pass --name NAME")
    if name in IMPORTED or name in sys.stdlib_module_names:
        raise CompileError(
            None,
            f"'{name}' cannot name the Python module: {name}.py would shadow the module of that name wherever it is imported; pass --name NAME",
        )


def generate(task, tree, name: str) -> dict[str, str]:
    low = lower_tree(task, tree, name)
    check_name(low.tree_name)
    return {f"{low.tree_name}.py": render("python.py.j2", **_context(low))}


def _context(low: Lowered) -> dict:
    task = low.task
    w = _Writer(low)
    body: list = []
    for op in low.input_ops + low.prelude:
        body += w.op(op)
    history = []
    for f in low.features:
        last = f"self.{f.state}"
        if f.op == "integral":
            history += [f"{last} = np.where(np.isnan({last}), {f.operand}, {last} + {f.operand})", f"{f.var} = {last}"]
        else:
            history += [f"{f.var} = np.where(np.isnan({last}), {f.operand}, {last})", f"{last} = {f.operand}"]
    tree = w.step(low.root) if low.root is not None else []
    action = task.action
    return {
        "name": low.tree_name,
        "task": task,
        "discrete": action.discrete,
        "obs_shape": tuple(task.obs_shape),
        "n_actions": action.n,
        "action_names": list(action.names),
        "default": _array(action.default_value()),
        "low": _array(action.low) if not action.discrete else None,
        "high": _array(action.high) if not action.discrete else None,
        "consts": [(var, _array(value)) for var, value in low.consts.items() if not low.is_scalar_const(var)],
        "skills": ["\n".join(_skill(sw)) for sw in low.skills.values()],
        "states": [(f.state, repr(f.shape), f"{f.op} of call site {f.site}") for f in low.features],
        "prelude": indent(body, 2),
        "history": indent(history, 2),
        "tree": indent(tree, 2),
        "env_kwargs": ", ".join(f"{k}={v!r}" for k, v in task.env_kwargs.items()),
        "obs_keys": [(f.key, f.size) for f in task.obs_fields] if keyed(task.obs_fields) else [],
        "obs_entries": [] if keyed(task.obs_fields) else [f.key for f in task.obs_fields],
        "obs_entries_what": "a Discrete space's integer"
        if task.obs_fields and task.obs_fields[0].key is None
        else "a tuple: its entries (Box and Discrete ones), in order",
        "env_actions": list(action.env_actions),
        "env_import": "import minigrid  # registers the MiniGrid environments\n    "
        if task.env_id.startswith(("MiniGrid-", "BabyAI-"))
        else "",
    }


def _array(value) -> str:
    value = np.asarray(value, dtype=np.float64)
    if value.ndim == 0:
        return f"np.float64({py_float(value)})"
    return f"np.array({_nested(value)}, dtype=np.float64)"


def _skill(sw: SkillWeights) -> list:
    """A skill's weights as module constants ``SKILL_NAME_…`` (a matrix one row per line)
    and its policy as the function ``skill_NAME(x)``, written with SkillNet.apply's numpy
    calls (its matrices transposed to ``[in, out]`` as apply multiplies them), so it acts
    bit for bit as the interpreter's skill."""
    p = f"SKILL_{sw.name}"
    lines = [f"# Skill {sw.name}: {sw.summary}; its policy's mean action, clipped to its bounds.", f"{p}_MEAN = {_array(sw.mean)}"]
    lines.append(f"{p}_STD = {_array(sw.std)}  # {sw.STD_NOTE}")
    for i, (w, b) in enumerate(sw.layers):
        rows = [f"    {_nested(row)}," for row in w.T]
        lines += [f"{p}_W{i} = np.array([  # [in, out]", *rows, "], dtype=np.float64)", f"{p}_B{i} = {_array(b)}"]
    lines += [f"{p}_LOW = {_array(sw.low)}", f"{p}_HIGH = {_array(sw.high)}", "", ""]
    lines += [f"def skill_{sw.name}(x):", f'    """Skill {sw.name}\'s action on x."""']
    if sw.in_shape == ():
        lines.append("    x = np.asarray(x, dtype=np.float64)[..., None]  # the skill reads a real")
    lo, hi = py_float(-sw.clip), py_float(sw.clip)
    lines.append(f"    h = np.minimum(np.maximum((x - {p}_MEAN) / {p}_STD, {lo}), {hi})")
    for i in range(len(sw.layers)):
        layer = f"np.matmul(h, {p}_W{i}) + {p}_B{i}"
        lines.append(f"    h = {layer}" if i == len(sw.layers) - 1 else f"    h = np.tanh({layer})")
    return lines + [f"    return np.minimum(np.maximum(h, {p}_LOW), {p}_HIGH)"]


def _nested(value) -> str:
    if value.ndim == 0:
        return py_float(value)
    return "[" + ", ".join(_nested(v) for v in value) + "]"


class _Writer:
    def __init__(self, low: Lowered):
        self.low = low

    def ref(self, var: str) -> str:
        if self.low.is_scalar_const(var):
            text = py_float(self.low.consts[var])
            return f"({text})" if text.startswith("-") else text
        return var

    def step(self, step) -> list:
        if isinstance(step, Cond):
            lines = [f"# {step.label}"]
            for op in step.ops:
                lines += self.op(op)
            return lines + [f"ok = float({self.ref(step.score)}) >= 0"]
        if isinstance(step, Act):
            lines = [f"# {step.label}"]
            for op in step.ops:
                lines += self.op(op)
            return lines + [f"return np.array({self.ref(step.value)}, dtype=np.float64)"]
        return [f"# {step.kind}"] + self._chain(step.kind, step.children)

    def _chain(self, kind: str, children: list) -> list:
        """The first child, then the rest inside ``if ok:`` (seq) or ``if not ok:``."""
        lines = self.step(children[0])
        if len(children) > 1:
            lines.append("if ok:" if kind == "seq" else "if not ok:")
            lines += ["    " + line for line in self._chain(kind, children[1:])]
        return lines

    def op(self, op) -> list:
        e, v = op.expr, op.var
        a = [self.ref(x) for x in op.args]
        if isinstance(e, ir.Neg):
            return [f"{v} = -{a[0]}"]
        if isinstance(e, ir.Index):
            return [f"{v} = {a[0]}[{e.index}]"]
        if isinstance(e, ir.Slice):
            return [f"{v} = {a[0]}[{e.start}:{e.stop}]"]
        if isinstance(e, ir.Subscript):
            items = [str(i) if isinstance(i, int) else f"{i[0]}:{i[1]}" for i in e.items]
            return [f"{v} = {a[0]}[{', '.join(items)}]"]
        if isinstance(e, ir.Reshape):
            return [f"{v} = {a[0]}.reshape({tuple(e.shape)!r})"]
        if isinstance(e, ir.Stack):
            return [f"{v} = np.stack([{', '.join(a)}])"]
        if isinstance(e, ir.BinOp):
            if e.op in ir.COMPARISONS:  # 1.0 / 0.0, as the interpreter computes it
                return [f"{v} = np.asarray(0.0) + ({a[0]} {e.op} {a[1]})"]
            if e.op != "@":
                return [f"{v} = {a[0]} {e.op} {a[1]}"]
            ra, rb = len(e.lhs.shape), len(e.rhs.shape)
            if ra == 2 and rb == 1:
                return [f"{v} = np.matmul({a[0]}, {a[1]}[..., None])[..., 0]"]
            if ra == 1 and rb == 2:
                return [f"{v} = np.matmul({a[0]}[..., None, :], {a[1]})[..., 0, :]"]
            if ra == 1 and rb == 1:
                return [f"{v} = np.sum({a[0]} * {a[1]}, -1)"]
            return [f"{v} = np.matmul({a[0]}, {a[1]})"]
        if isinstance(e, ir.Skill):
            return [f"{v} = skill_{e.name}({a[0]})"]
        if isinstance(e, ir.Call):
            return (
                [f"{v} = {_call(e, a)}"]
                if e.fn != "softmax"
                else [
                    f"{v} = np.exp({a[0]} - np.max({a[0]}, axis=-1, keepdims=True))",
                    f"{v} = {v} / np.sum({v}, axis=-1, keepdims=True)",
                ]
            )
        raise TypeError(f"no Python for {type(e).__name__}")


_NUMPY = {"abs": "np.abs", "atan2": "np.arctan2", "min": "np.minimum", "max": "np.maximum"}


def _call(e: ir.Call, a: list) -> str:
    fn = e.fn
    if fn == "sigmoid":
        return f"0.5 * (1.0 + np.tanh(0.5 * {a[0]}))"
    if fn == "relu":
        return f"np.maximum({a[0]}, 0.0)"
    if fn == "dot":
        return f"np.sum({a[0]} * {a[1]}, -1)"
    if fn == "norm":
        return f"np.sqrt(np.sum({a[0]} * {a[0]}, -1))"
    if fn == "sum":
        return f"np.sum({a[0]}, -1)"
    if fn == "mean":
        return f"np.sum({a[0]}, -1) / {size(e.args[0].shape)}"
    if fn == "clip":
        return f"np.minimum(np.maximum({a[0]}, {a[1]}), {a[2]})"
    if fn in ir.REDUCTIONS:
        rank = len(e.args[0].shape)
        nonzero = f"(np.asarray(0.0) + ({a[0]} != 0.0))"
        count = f"np.sum({nonzero}, {tuple(range(-rank, 0))!r})" if rank else nonzero
        if fn == "any":
            return f"np.asarray(0.0) + ({count} > 0.0)"
        return f"np.asarray(0.0) + ({count} == {float(size(e.args[0].shape))!r})"
    return f"{_NUMPY.get(fn, 'np.' + fn)}({', '.join(a)})"
