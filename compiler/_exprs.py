"""Checking expressions: AST expression → typed :mod:`btc.runtime.expr` IR, with every
shape inferred statically and every mistake reported at its span."""

from __future__ import annotations

import difflib
import math

import numpy as np

from btc.runtime import expr as ir

from . import ast
from ._source import CompileError

HISTORY_OPS = ("integral", "prev")


def suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def describe(shape: tuple) -> str:
    if shape == ():
        return "real"
    if len(shape) == 1:
        return f"vec[{shape[0]}]"
    return "mat[" + ", ".join(str(d) for d in shape) + "]"


def number(node: ast.Number) -> float:
    if not math.isfinite(node.value):
        raise CompileError(node.span, f"number {node.text} is not finite (it overflows a 64-bit float)")
    return node.value


class Scope:
    """What names an expression may read.

    ``values`` maps a name to an IR expression (an input, an argument, a parameter, a
    ``let``).  ``what`` says in error messages what kind of place this is.
    """

    def __init__(self, values: dict, what: str, history: bool = False, functions=True):
        self.values = values
        self.what = what
        self.history = history  # are integral/prev allowed here?
        self.functions = functions
        self.slots: list = []  # History nodes created, in order


class ExprChecker:
    def __init__(self, scope: Scope):
        self.scope = scope

    def check(self, node) -> ir.Expr:
        method = getattr(self, "_" + type(node).__name__, None)
        if method is None:
            raise CompileError(node.span, f"this is not an expression that can appear in {self.scope.what}")
        return method(node)

    # ---- leaves
    def _Number(self, node: ast.Number):
        return ir.Const((), np.asarray(number(node)))

    def _String(self, node: ast.String):
        raise CompileError(node.span, f"a string cannot appear in {self.scope.what}")

    def _Name(self, node: ast.Name):
        value = self.scope.values.get(node.id)
        if value is None:
            raise CompileError(node.span, f"unknown name '{node.id}' in {self.scope.what}" + suggest(node.id, self.scope.values))
        return value

    # ---- composite
    def _Neg(self, node: ast.Neg):
        operand = self.check(node.operand)
        if isinstance(operand, ir.Const):
            return ir.Const(operand.shape, -operand.value)
        return ir.Neg(operand.shape, operand)

    def _Vector(self, node: ast.Vector):
        if not node.items:
            raise CompileError(node.span, "empty vector")
        items = [self.check(i) for i in node.items]
        first = items[0].shape
        for item, src in zip(items, node.items):
            if item.shape != first:
                raise CompileError(
                    src.span, f"vector items must all have one shape: this is {describe(item.shape)}, the first is {describe(first)}"
                )
        if len(first) >= 2:
            raise CompileError(node.span, "only vectors and matrices are supported (this literal has rank 3)")
        shape = (len(items),) + first
        consts = [i for i in items if isinstance(i, ir.Const)]
        if len(consts) == len(items):
            return ir.Const(shape, np.stack([np.asarray(i.value, dtype=np.float64) for i in consts]))
        return ir.Stack(shape, tuple(items))

    def _BinOp(self, node: ast.BinOp):
        if node.op == ">=":
            raise CompileError(node.span, f"a comparison cannot appear in {self.scope.what}; a condition succeeds where its score is >= 0")
        lhs, rhs = self.check(node.lhs), self.check(node.rhs)
        a, b = lhs.shape, rhs.shape
        if node.op == "@":
            shape = _matmul_shape(a, b)
            if shape is None:
                raise CompileError(node.span, f"cannot multiply {describe(a)} @ {describe(b)}: the inner sizes differ")
        else:
            shape = _broadcast(a, b)
            if shape is None:
                raise CompileError(
                    node.span, f"shape mismatch: {describe(a)} {node.op} {describe(b)} (shapes must be equal, or one a real)"
                )
        if isinstance(lhs, ir.Const) and isinstance(rhs, ir.Const):
            value = ir.evaluate(ir.BinOp(shape, node.op, lhs, rhs), {})
            return ir.Const(shape, np.asarray(value, dtype=np.float64))
        return ir.BinOp(shape, node.op, lhs, rhs)

    def _Index(self, node: ast.Index):
        base = self.check(node.base)
        if not base.shape:
            raise CompileError(node.base.span, "cannot index a real")
        n = base.shape[0] if len(base.shape) == 1 else base.shape[0]
        if isinstance(node.index, ast.SliceSpec):
            start = self._static_int(node.index.start, 0)
            stop = self._static_int(node.index.stop, n)
            start, stop = _norm(start, n), _norm(stop, n)
            if not 0 <= start < stop <= n:
                raise CompileError(node.index.span, f"empty or out-of-range slice {start}:{stop} of {describe(base.shape)}")
            if len(base.shape) != 1:
                raise CompileError(node.span, "only vectors can be sliced")
            return ir.Slice((stop - start,), base, start, stop)
        i = self._static_int(node.index, None)
        j = _norm(i, n)
        if not 0 <= j < n:
            raise CompileError(node.index.span, f"index {i} is out of range for {describe(base.shape)}")
        if len(base.shape) == 2:
            raise CompileError(node.span, "index a matrix's rows with a vector of their expressions instead")
        return ir.Index((), base, j)

    def _static_int(self, node, default):
        if node is None:
            return default
        value = self.check(node)
        if not isinstance(value, ir.Const) or value.shape != () or float(value.value) != int(value.value):
            raise CompileError(node.span, "an index must be a whole number written in the source")
        return int(value.value)

    def _Call(self, node: ast.Call):
        fn = node.func.id
        if fn in HISTORY_OPS:
            return self._history(node)
        if fn not in ir.FUNCTIONS or not self.scope.functions:
            known = ", ".join(sorted(ir.FUNCTIONS) + list(HISTORY_OPS))
            raise CompileError(node.func.span, f"unknown function '{fn}'" + (suggest(fn, ir.FUNCTIONS) or f" (functions: {known})"))
        if node.keywords:
            raise CompileError(node.keywords[0].span, f"'{fn}' takes no keyword arguments")
        arity = ir.FUNCTIONS[fn]
        if len(node.args) != arity:
            raise CompileError(node.span, f"'{fn}' takes {arity} argument{'s' if arity > 1 else ''}, {len(node.args)} given")
        args = [self.check(a) for a in node.args]
        shapes = [a.shape for a in args]
        if fn in ir.ELEMENTWISE:
            shape = shapes[0]
        elif fn == "dot":
            if len(shapes[0]) != 1 or shapes[0] != shapes[1]:
                raise CompileError(node.span, f"dot needs two vectors of one length, not {describe(shapes[0])} and {describe(shapes[1])}")
            shape = ()
        elif fn in ("norm", "sum", "mean", "softmax"):
            if len(shapes[0]) != 1:
                raise CompileError(node.args[0].span, f"'{fn}' needs a vector, not {describe(shapes[0])}")
            shape = shapes[0] if fn == "softmax" else ()
        else:
            shape = shapes[0]
            for s, src in zip(shapes[1:], node.args[1:]):
                shape = _broadcast(shape, s)
                if shape is None:
                    raise CompileError(src.span, f"shape mismatch in '{fn}': {describe(s)}")
        return ir.Call(shape, fn, tuple(args))

    def _history(self, node: ast.Call):
        fn = node.func.id
        if not self.scope.history:
            raise CompileError(node.func.span, f"'{fn}' can only be used in a node definition's body")
        if len(node.args) != 1 or node.keywords:
            raise CompileError(node.span, f"'{fn}' takes 1 argument")
        operand = self.check(node.args[0])
        for kind, name in ir.refs(operand):
            if kind == "param":
                raise CompileError(
                    node.args[0].span,
                    f"'{fn}' over parameter '{name}': history operators may only read arguments and constants, "
                    "so that their values are features computed once per tick",
                )
        if any(isinstance(e, ir.History) for e in _all(operand)):
            raise CompileError(node.args[0].span, "history operators cannot be nested")
        h = ir.History(operand.shape, fn, operand, len(self.scope.slots))
        self.scope.slots.append(h)
        return h


def _all(e):
    yield e
    for c in ir.children(e):
        yield from _all(c)


def _norm(i: int, n: int) -> int:
    return i + n if i < 0 else i


def _broadcast(a: tuple, b: tuple):
    if a == b:
        return a
    if a == ():
        return b
    if b == ():
        return a
    return None


def _matmul_shape(a: tuple, b: tuple):
    if len(a) == 2 and len(b) == 1:
        return (a[0],) if a[1] == b[0] else None
    if len(a) == 1 and len(b) == 2:
        return (b[1],) if a[0] == b[0] else None
    if len(a) == 1 and len(b) == 1:
        return () if a == b else None
    if len(a) == 2 and len(b) == 2:
        return (a[0], b[1]) if a[1] == b[0] else None
    return None


def constant(node, what: str) -> np.ndarray:
    """A constant written in the source: a number or a (nested) vector of numbers."""
    value = ExprChecker(Scope({}, what, functions=False)).check(node)
    if not isinstance(value, ir.Const):
        raise CompileError(node.span, f"{what} must be a constant")
    return np.asarray(value.value, dtype=np.float64)
