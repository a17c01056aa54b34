"""Typed expression IR for node bodies, call arguments and task inputs.

Every expression carries its static shape: ``()`` for a real, ``(n,)`` for a vector,
``(m, n)`` for a matrix, ``(a, b, c)`` for a 3-D array (an image observation).  Values may carry any number of leading batch dimensions; the
static shape always describes the trailing ones.  The same IR is evaluated with numpy
(the tick interpreter) and with torch (the soft semantics), through a small table of
array operations, so the two can never drift apart.

History operators (``integral``, ``prev``) appear as :class:`History` nodes.  The
compiler guarantees their operand depends on no parameter, so their values are
parameter-free features that the runtime computes once per tick and passes in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

Shape = tuple


@dataclass(frozen=True, eq=False)
class Expr:
    shape: Shape


@dataclass(frozen=True, eq=False)
class Const(Expr):
    value: np.ndarray


@dataclass(frozen=True, eq=False)
class Ref(Expr):
    """A named value: ``obs``, a task input, a node argument or a parameter."""

    name: str
    kind: str  # "obs" | "input" | "arg" | "param"


@dataclass(frozen=True, eq=False)
class Call(Expr):
    fn: str
    args: tuple


@dataclass(frozen=True, eq=False)
class BinOp(Expr):
    op: str  # + - * / @, or a comparison (COMPARISONS), which gives 1.0 or 0.0
    lhs: Expr
    rhs: Expr


COMPARISONS = ("==", "!=", "<", "<=", ">", ">=")


@dataclass(frozen=True, eq=False)
class Neg(Expr):
    operand: Expr


@dataclass(frozen=True, eq=False)
class Index(Expr):
    base: Expr
    index: int


@dataclass(frozen=True, eq=False)
class Slice(Expr):
    base: Expr
    start: int
    stop: int


@dataclass(frozen=True, eq=False)
class Subscript(Expr):
    """``x[i, j, a:b]`` on an array of rank ≥ 2: one item per leading axis, an ``int``
    (the axis is dropped) or a ``(start, stop)`` pair (kept); axes after them are kept
    whole.  Vectors use :class:`Index` and :class:`Slice`."""

    base: Expr
    items: tuple


@dataclass(frozen=True, eq=False)
class Reshape(Expr):
    """The base's elements, row-major, in a new static shape (one key of a dictionary
    observation, read out of the flat observation vector)."""

    base: Expr


@dataclass(frozen=True, eq=False)
class Stack(Expr):
    """A vector (or matrix) literal ``[a, b, …]``."""

    items: tuple


@dataclass(frozen=True, eq=False)
class History(Expr):
    """``integral(e)`` or ``prev(e)``; ``slot`` numbers the node's history features."""

    op: str  # "integral" | "prev"
    operand: Expr
    slot: int


@dataclass(frozen=True, eq=False)
class Skill(Expr):
    """A call of a pre-trained skill, ``forward(x)``: its frozen policy applied to the
    argument.  ``net`` is a :class:`btc.runtime.skills.SkillNet`; its weights are
    constants of the expression (no parameter, no gradient into them)."""

    name: str
    arg: Expr
    net: Any


# Functions callable in expressions: name -> (arity, kind).  The checker uses the kind to
# infer shapes; the evaluator below implements each one for numpy and torch.
ELEMENTWISE = ("exp", "log", "tanh", "sin", "cos", "abs", "sqrt", "sigmoid", "relu", "sign")
FUNCTIONS = {
    **{name: 1 for name in ELEMENTWISE},
    "dot": 2,
    "norm": 1,
    "sum": 1,
    "mean": 1,
    "softmax": 1,
    "atan2": 2,
    "min": 2,
    "max": 2,
    "clip": 3,
    "any": 1,
    "all": 1,
}
# any/all: 1.0 where some/every element of an array of any shape is nonzero, else 0.0
REDUCTIONS = ("any", "all")


class _Numpy:
    """Array operations for numpy values."""

    @staticmethod
    def asarray(v):
        return np.asarray(v, dtype=np.float64)

    stack = staticmethod(lambda items, axis: np.stack(np.broadcast_arrays(*items), axis=axis))
    matmul = staticmethod(np.matmul)
    matvec = staticmethod(lambda a, b: np.matmul(a, b[..., None])[..., 0])  # matrices (…, O, I) times vectors (…, I)
    sum = staticmethod(lambda v, axis: np.sum(v, axis=axis))
    atan2 = staticmethod(np.arctan2)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    clip = staticmethod(lambda v, lo, hi: np.minimum(np.maximum(v, lo), hi))
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    tanh = staticmethod(np.tanh)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    abs = staticmethod(np.abs)
    sqrt = staticmethod(np.sqrt)
    sign = staticmethod(np.sign)
    sigmoid = staticmethod(lambda v: 0.5 * (1.0 + np.tanh(0.5 * v)))
    relu = staticmethod(lambda v: np.maximum(v, 0.0))

    @staticmethod
    def softmax(v):
        z = np.exp(v - np.max(v, axis=-1, keepdims=True))
        return z / np.sum(z, axis=-1, keepdims=True)


NUMPY = _Numpy


def _lift(value, from_rank: int, to_rank: int):
    """Add trailing unit axes so a lower-rank operand broadcasts against a higher one."""
    for _ in range(to_rank - from_rank):
        value = value[..., None]
    return value


def evaluate(expr: Expr, env: Mapping[str, Any], xp=NUMPY, history: Mapping[int, Any] | None = None):
    """Evaluate ``expr``; ``env`` maps every :class:`Ref` name to its value."""
    return _Evaluator(env, xp, history or {}).eval(expr)


class _Evaluator:
    def __init__(self, env, xp, history):
        self.env, self.xp, self.history = env, xp, history

    def eval(self, e: Expr):
        method: Callable = getattr(self, "_" + type(e).__name__)
        return method(e)

    def _Const(self, e: Const):
        return self.xp.asarray(e.value)

    def _Ref(self, e: Ref):
        return self.env[e.name]

    def _History(self, e: History):
        return self.history[e.slot]

    def _Neg(self, e: Neg):
        return -self.eval(e.operand)

    def _Skill(self, e: Skill):
        return e.net.apply(self.eval(e.arg), self.xp)

    def _Index(self, e: Index):
        return self.eval(e.base)[..., e.index]

    def _Slice(self, e: Slice):
        return self.eval(e.base)[..., e.start : e.stop]

    def _Subscript(self, e: Subscript):
        rank = len(e.base.shape)
        items = tuple(i if isinstance(i, int) else slice(i[0], i[1]) for i in e.items)
        return self.eval(e.base)[(Ellipsis,) + items + (slice(None),) * (rank - len(items))]

    def _Reshape(self, e: Reshape):
        v = self.eval(e.base)
        batch = tuple(v.shape[: len(v.shape) - len(e.base.shape)])
        return v.reshape(batch + tuple(e.shape))

    def _Stack(self, e: Stack):
        items = [self.eval(item) for item in e.items]
        return self.xp.stack(items, axis=-1 - len(e.items[0].shape))

    def _BinOp(self, e: BinOp):
        a, b = self.eval(e.lhs), self.eval(e.rhs)
        ra, rb = len(e.lhs.shape), len(e.rhs.shape)
        if e.op == "@":
            return _matmul(self.xp, a, b, ra, rb)
        r = max(ra, rb)
        a, b = _lift(a, ra, r), _lift(b, rb, r)
        if e.op == "+":
            return a + b
        if e.op == "-":
            return a - b
        if e.op == "*":
            return a * b
        if e.op in COMPARISONS:
            return _compare(self.xp, e.op, a, b)
        return a / b

    def _Call(self, e: Call):
        xp = self.xp
        args = [self.eval(a) for a in e.args]
        ranks = [len(a.shape) for a in e.args]
        fn = e.fn
        if fn in ELEMENTWISE:
            return getattr(xp, fn)(args[0])
        if fn == "dot":
            r = max(ranks)
            return xp.sum(_lift(args[0], ranks[0], r) * _lift(args[1], ranks[1], r), -1)
        if fn == "norm":
            return xp.sqrt(xp.sum(args[0] * args[0], -1))
        if fn == "sum":
            return xp.sum(args[0], -1)
        if fn == "mean":
            return xp.sum(args[0], -1) / e.args[0].shape[-1]
        if fn == "softmax":
            return xp.softmax(args[0])
        if fn in REDUCTIONS:
            axes = tuple(range(-ranks[0], 0))
            nonzero = _compare(xp, "!=", args[0], 0.0)
            count = xp.sum(nonzero, axes) if axes else nonzero
            return _compare(xp, ">", count, 0.0) if fn == "any" else _compare(xp, "==", count, float(np.prod(e.args[0].shape)))
        r = max(ranks)
        lifted = [_lift(a, k, r) for a, k in zip(args, ranks)]
        if fn == "atan2":
            return xp.atan2(*lifted)
        if fn == "min":
            return xp.minimum(*lifted)
        if fn == "max":
            return xp.maximum(*lifted)
        if fn == "clip":
            return xp.clip(*lifted)
        raise AssertionError(f"unknown function {fn}")


_COMPARE = {
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


def _compare(xp, op: str, a, b):
    """A comparison as 1.0 / 0.0 in the operands' float type (numpy and torch alike: a
    float zero plus a boolean array promotes to the float's type)."""
    return xp.asarray(0.0) + _COMPARE[op](a, b)


def _matmul(xp, a, b, ra, rb):
    if ra == 2 and rb == 1:
        return xp.matvec(a, b)
    if ra == 1 and rb == 2:
        return xp.matmul(a[..., None, :], b)[..., 0, :]
    if ra == 1 and rb == 1:
        return xp.sum(a * b, -1)
    return xp.matmul(a, b)


def refs(expr: Expr) -> set:
    """The (kind, name) pairs an expression reads."""
    out: set = set()
    _walk(expr, lambda e: out.add((e.kind, e.name)) if isinstance(e, Ref) else None)
    return out


def _walk(e: Expr, visit) -> None:
    visit(e)
    for child in children(e):
        _walk(child, visit)


def children(e: Expr) -> tuple:
    if isinstance(e, (BinOp,)):
        return (e.lhs, e.rhs)
    if isinstance(e, (Neg, History)):
        return (e.operand,)
    if isinstance(e, Skill):
        return (e.arg,)
    if isinstance(e, (Index, Slice, Subscript, Reshape)):
        return (e.base,)
    if isinstance(e, Stack):
        return e.items
    if isinstance(e, Call):
        return e.args
    return ()


def histories(expr: Expr) -> list:
    """The history nodes of an expression, in slot order."""
    out: list = []
    _walk(expr, lambda e: out.append(e) if isinstance(e, History) else None)
    return sorted(out, key=lambda h: h.slot)


def substitute(expr: Expr, env: Mapping[str, Expr]) -> Expr:
    """Replace argument references by expressions (used to turn a history operand
    inside a node body into a feature over the task's inputs)."""
    if isinstance(expr, Ref) and expr.kind == "arg":
        return env[expr.name]
    if isinstance(expr, BinOp):
        return BinOp(expr.shape, expr.op, substitute(expr.lhs, env), substitute(expr.rhs, env))
    if isinstance(expr, Neg):
        return Neg(expr.shape, substitute(expr.operand, env))
    if isinstance(expr, History):
        return History(expr.shape, expr.op, substitute(expr.operand, env), expr.slot)
    if isinstance(expr, Skill):
        return Skill(expr.shape, expr.name, substitute(expr.arg, env), expr.net)
    if isinstance(expr, Index):
        return Index(expr.shape, substitute(expr.base, env), expr.index)
    if isinstance(expr, Slice):
        return Slice(expr.shape, substitute(expr.base, env), expr.start, expr.stop)
    if isinstance(expr, Subscript):
        return Subscript(expr.shape, substitute(expr.base, env), expr.items)
    if isinstance(expr, Reshape):
        return Reshape(expr.shape, substitute(expr.base, env))
    if isinstance(expr, Stack):
        return Stack(expr.shape, tuple(substitute(i, env) for i in expr.items))
    if isinstance(expr, Call):
        return Call(expr.shape, expr.fn, tuple(substitute(a, env) for a in expr.args))
    return expr
