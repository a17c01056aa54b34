"""Checking expressions: AST expression → typed :mod:`btc.runtime.expr` IR, with every
shape inferred statically and every mistake reported at its span."""

from __future__ import annotations

import difflib
import math
from contextvars import ContextVar
from dataclasses import dataclass, field

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.task import keyed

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
    if len(shape) == 2:
        return f"mat[{shape[0]}, {shape[1]}]"
    return "array[" + ", ".join(str(d) for d in shape) + "]"


def describe_obs(task) -> str:
    """A task's observation as it reads it: a Box's shape, a dictionary's keys, a tuple's
    entries, or a Discrete's integer (each as the flat vector ``obs`` denotes)."""
    fields = task.obs_fields
    if not fields:
        return describe(task.obs_shape)
    if keyed(fields):
        return "{" + ", ".join(f'"{f.key}": {describe(f.shape)}' for f in fields) + "}"
    if fields[0].key is None:
        return f"a Discrete's int, read as {describe(task.obs_shape)}"
    entries = ", ".join("int" if f.dtype == "discrete" else describe(f.shape) for f in fields)
    return f"({entries}), read as {describe(task.obs_shape)}"


@dataclass(eq=False)
class DictValue:
    """A dictionary observation (``obs``): only its keys can be read, ``obs["image"]``."""

    name: str
    fields: dict  # key -> ir.Expr over the flat observation vector
    unreadable: dict = field(default_factory=dict)  # key -> what it holds, for a key no expression can read (text)
    readable: str = "Box and Discrete"  # what the readable keys are, for that error

    def field(self, key: ast.String) -> ir.Expr:
        value = self.fields.get(key.value)
        if value is None and key.value in self.unreadable:
            listed = ", ".join(f'"{k}"' for k in self.fields)
            instead = f"read one of its {self.readable} keys instead, {listed}" if listed else f"it has no {self.readable} key"
            raise CompileError(
                key.span, f"key \"{key.value}\" of '{self.name}' is {self.unreadable[key.value]}, which btc cannot read: {instead}"
            )
        if value is None:
            listed = ", ".join(f'"{k}"' for k in self.fields)
            keys = f"its keys are {listed}" if self.fields else "it has none"
            raise CompileError(key.span, f"'{self.name}' has no key \"{key.value}\"" + (suggest(key.value, self.fields) or f"; {keys}"))
        return value


def info_value(info: dict) -> DictValue:
    """What ``info`` denotes in a report or a skill's reward: a step's numeric keys, each
    read as ``info.KEY``; its other keys are named with what they hold, not as missing."""
    from btc.runtime.skills import numeric_info, unreadable_info

    keys = {k: ir.Ref(shape, "info." + k, "info") for k, shape in numeric_info(info).items()}
    return DictValue("info", keys, unreadable_info(info), readable="numeric")


def unreadable_names(info: DictValue, taken) -> dict:
    """For :class:`Scope`'s ``elsewhere``: the info keys read bare (``gauge`` for
    ``info["gauge"]``) that hold what btc cannot read, with what they hold."""
    listed = ", ".join(f'"{k}"' for k in info.fields)
    instead = f"its numeric keys are {listed}" if listed else "it has no numeric key"
    return {
        key: f'the step\'s info key "{key}" is {what}, which btc cannot read; {instead}'
        for key, what in info.unreadable.items()
        if key.isidentifier() and key not in taken
    }


@dataclass(eq=False)
class Library:
    """Named constants (``const``), functions (``function``) and skills (``skill``) of a
    program: every expression may read them.  A function is inlined where it is called;
    a skill is its frozen policy, its weights loaded at the first call."""

    consts: dict = field(default_factory=dict)  # name -> ir.Const
    functions: dict = field(default_factory=dict)  # name -> ast.NodeDef
    skills: dict = field(default_factory=dict)  # name -> btc.runtime.skills.SkillSpec
    skill_nets: dict = field(default_factory=dict)  # name -> its loaded SkillNet
    skill_names: set = field(default_factory=set)  # the file's skill blocks, known before any constant is checked
    nodes: dict = field(default_factory=dict)  # name -> NodeTemplate: the conditions and actions, which expressions cannot call


LIBRARY: ContextVar = ContextVar("btc_library", default=None)  # the program being checked
MAX_INLINED = 10_000  # function bodies one call may expand to


def number(node: ast.Number) -> float:
    if not math.isfinite(node.value):
        raise CompileError(node.span, f"number {node.text} is not finite (it overflows a 64-bit float)")
    return node.value


class NameMistake(CompileError):
    """A mistake no argument sizes could avoid (an unknown name or function, history over
    a parameter): reported even in a definition that nothing calls."""


class Scope:
    """What names an expression may read.

    ``values`` maps a name to an IR expression (an input, an argument, a parameter, a
    ``let``).  ``what`` says in error messages what kind of place this is.
    """

    def __init__(
        self,
        values: dict,
        what: str,
        history: bool = False,
        functions=True,
        library: Library | None = None,
        components: dict | None = None,
        constant: bool = False,
        elsewhere: dict | None = None,
    ):
        self.values = values
        self.elsewhere = elsewhere or {}  # a name other places read -> where, for the message
        self.components = components or {}  # an input's component name -> how to read it, e.g. "x[0]"
        self.what = what
        self.history = history  # are integral/prev allowed here?
        self.functions = functions
        self.constant = constant  # is this a constant, computed once (no skill may be called)?
        self.library = library if library is not None else (LIBRARY.get() or Library())
        self.slots: list = []  # History nodes created, in order
        self.calling: tuple = ()  # the functions being inlined, innermost last
        self.inlined: list = [0, None, ""]  # bodies inlined under the outermost call (its span, its name): shared by nested scopes


def _folded(node, expr: ir.Expr) -> ir.Const:
    """An operation on constants, computed now; one that overflows is an error at ``node``."""
    with np.errstate(all="ignore"):
        value = np.asarray(ir.evaluate(expr, {}), dtype=np.float64)
    if not np.all(np.isfinite(value)):
        raise CompileError(node.span, "this constant expression is not finite (it overflows a 64-bit float)")
    return ir.Const(expr.shape, value)


def check_function_names(definition: ast.NodeDef, library: Library) -> None:
    """A function nothing calls, its body checked with real arguments: only a
    :class:`NameMistake` is reported (a call's arguments may have any shapes)."""
    values: dict = {f.name.id: ir.Ref((), f.name.id, "arg") for f in definition.formals}
    checker = ExprChecker(Scope(values, f"the body of function '{definition.name.id}'", library=library))
    try:
        for let in definition.lets:
            values[let.name.id] = checker.check_any(let.expr)
        checker.check(definition.body)
    except NameMistake:
        raise
    except CompileError:
        pass


def component_reads(inputs) -> dict:
    """Each input component's name -> the expression that reads it (``x[0]``)."""
    return {c: f"{i.name}[{k}]" for i in inputs for k, c in enumerate(i.components or ())}


class ExprChecker:
    def __init__(self, scope: Scope):
        self.scope = scope

    def check(self, node) -> ir.Expr:
        value = self.check_any(node)
        if isinstance(value, DictValue):
            keys = ", ".join(f'{value.name}["{k}"]' for k in value.fields)
            raise CompileError(node.span, f"'{value.name}' is a dictionary observation; read one of its keys: {keys}")
        return value

    def check_any(self, node):
        """An expression's value, or a :class:`DictValue` (where a key may be read)."""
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
            value = self.scope.library.consts.get(node.id) if self.scope.functions else None
        if value is None and node.id in self.scope.components:
            raise CompileError(
                node.span,
                f"unknown name '{node.id}' in {self.scope.what}; it is the name printed trees give"
                f" {self.scope.components[node.id]}: write {self.scope.components[node.id]}",
            )
        if value is None and node.id in self.scope.elsewhere:
            raise CompileError(node.span, f"'{node.id}' cannot be read in {self.scope.what}: {self.scope.elsewhere[node.id]}")
        if value is None:
            known = list(self.scope.values) + (list(self.scope.library.consts) if self.scope.functions else [])
            raise NameMistake(node.span, f"unknown name '{node.id}' in {self.scope.what}" + suggest(node.id, known))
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
        lhs, rhs = self.check(node.lhs), self.check(node.rhs)
        if node.op in ir.COMPARISONS:
            self._parameter_free(node, f"the comparison '{node.op}'", lhs, rhs)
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
        if node.op == "/" and isinstance(rhs, ir.Const) and np.any(np.asarray(rhs.value) == 0):
            raise CompileError(node.rhs.span, "division by zero: this divisor is the constant 0" + _where_zero(rhs))
        expr = ir.BinOp(shape, node.op, lhs, rhs)
        return _folded(node, expr) if isinstance(lhs, ir.Const) and isinstance(rhs, ir.Const) else expr

    def _parameter_free(self, node, what: str, *operands) -> None:
        """Comparisons, any and all give 0 or 1 (no gradient): like history, they are
        features of the state computed once per tick, so they read no parameter."""
        for operand in operands:
            for kind, name in sorted(ir.refs(operand)):
                if kind == "param":
                    raise CompileError(
                        node.span,
                        f"{what} reads parameter '{name}': comparisons, any and all give 0 or 1 with no gradient, so they may only "
                        "read inputs, arguments and constants (a condition succeeds where its score is >= 0)",
                    )

    def _Index(self, node: ast.Index):
        base = self.check_any(node.base)
        if isinstance(base, DictValue):
            if not isinstance(node.index, ast.String):
                keys = ", ".join(f'"{k}"' for k in base.fields)
                raise CompileError(node.index.span, f"'{base.name}' is a dictionary observation: index it with a key, one of {keys}")
            return base.field(node.index)
        if isinstance(node.index, ast.String):
            raise CompileError(node.index.span, f"a key indexes a dictionary observation; this is {describe(base.shape)}")
        if not base.shape:
            raise CompileError(node.base.span, "cannot index a real")
        if len(base.shape) >= 2:
            return self._subscript(node, base)
        if isinstance(node.index, ast.Subscripts):
            raise CompileError(node.index.span, f"{len(node.index.items)} subscripts for {describe(base.shape)}, which has 1 axis")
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

    def _subscript(self, node: ast.Index, base: ir.Expr) -> ir.Expr:
        """``m[i]``, ``m[i, j]``, ``a[:, :, 0]`` on an array of rank >= 2."""
        subs = node.index.items if isinstance(node.index, ast.Subscripts) else [node.index]
        shape = base.shape
        if len(subs) > len(shape):
            raise CompileError(node.index.span, f"{len(subs)} subscripts for {describe(shape)}, which has {len(shape)} axes")
        if len(shape) == 2 and len(subs) == 1 and not isinstance(subs[0], ast.SliceSpec):
            raise CompileError(node.span, "index a matrix's rows with a vector of their expressions instead (or write m[i, j])")
        items: list = []
        out: list = []
        for axis, (sub, n) in enumerate(zip(subs, shape)):
            if isinstance(sub, ast.SliceSpec):
                start = _norm(self._static_int(sub.start, 0), n)
                stop = _norm(self._static_int(sub.stop, n), n)
                if not 0 <= start < stop <= n:
                    raise CompileError(
                        sub.span, f"empty or out-of-range slice {start}:{stop} of axis {axis} (size {n}) of {describe(shape)}"
                    )
                items.append((start, stop))
                out.append(stop - start)
            else:
                i = self._static_int(sub, None)
                j = _norm(i, n)
                if not 0 <= j < n:
                    raise CompileError(sub.span, f"index {i} is out of range for axis {axis} (size {n}) of {describe(shape)}")
                items.append(j)
        result_shape = tuple(out) + tuple(shape[len(subs) :])
        if isinstance(base, ir.Const):
            value = ir.evaluate(ir.Subscript(result_shape, base, tuple(items)), {})
            return ir.Const(result_shape, np.asarray(value, dtype=np.float64))
        return ir.Subscript(result_shape, base, tuple(items))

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
        if self.scope.constant and (fn in self.scope.library.skill_names or fn in self.scope.library.skills):
            raise CompileError(
                node.func.span,
                f"skill '{fn}' is a policy evaluated every tick on what it observes, so it cannot be used in a constant "
                f"(computed once, from numbers, constants and functions): call {fn}(…) in an input, a node body or a node call's argument",
            )
        if self.scope.functions and fn in self.scope.library.functions and fn not in ir.FUNCTIONS:
            return self._inline(node, self.scope.library.functions[fn])
        if self.scope.functions and fn in self.scope.library.skills:
            from ._skill_check import skill_call

            return skill_call(self, node, self.scope.library.skills[fn], self.scope.library.skill_nets)
        if not self.scope.functions and (fn in ir.FUNCTIONS or fn in self.scope.library.functions):
            raise CompileError(
                node.func.span,
                f"'{fn}' cannot be called in {self.scope.what}, which is written with numbers and arithmetic on them: write the value itself",
            )
        if fn not in ir.FUNCTIONS and fn in self.scope.library.nodes:
            kind = self.scope.library.nodes[fn].kind
            raise CompileError(
                node.func.span,
                f"'{fn}' is {'an' if kind == 'action' else 'a'} {kind} node, which an expression cannot call: nodes are combined "
                f"by a grammar or a tree; to share an expression between nodes, write it as a function",
            )
        if fn not in ir.FUNCTIONS or not self.scope.functions:
            library = [*self.scope.library.functions, *self.scope.library.skills]
            known = ", ".join(sorted(ir.FUNCTIONS) + list(HISTORY_OPS) + library)
            raise NameMistake(
                node.func.span, f"unknown function '{fn}'" + (suggest(fn, [*ir.FUNCTIONS, *library]) or f" (functions: {known})")
            )
        if node.keywords:
            raise CompileError(node.keywords[0].span, f"'{fn}' takes no keyword arguments")
        arity = ir.FUNCTIONS[fn]
        if len(node.args) != arity:
            raise CompileError(node.span, f"'{fn}' takes {arity} argument{'s' if arity > 1 else ''}, {len(node.args)} given")
        args = [self.check(a) for a in node.args]
        shapes = [a.shape for a in args]
        if fn in DOMAINS and isinstance(args[0], ir.Const):
            test, needs = DOMAINS[fn]
            bad = np.asarray(args[0].value)[~test(np.asarray(args[0].value))]
            if bad.size:
                raise CompileError(node.args[0].span, f"'{fn}' needs {needs}, and this constant is {bad.flat[0]:g}")
        if fn in ir.ELEMENTWISE:
            shape = shapes[0]
        elif fn == "dot":
            if len(shapes[0]) != 1 or shapes[0] != shapes[1]:
                raise CompileError(node.span, f"dot needs two vectors of one length, not {describe(shapes[0])} and {describe(shapes[1])}")
            shape = ()
        elif fn in ir.REDUCTIONS:
            self._parameter_free(node, f"'{fn}'", *args)
            shape = ()
        elif fn in ("sum", "mean") and len(shapes[0]) > 1:  # every element, read row-major as one vector
            flat = (int(np.prod(shapes[0])),)
            args = [ir.Const(flat, np.ravel(args[0].value)) if isinstance(args[0], ir.Const) else ir.Reshape(flat, args[0])]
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
        expr = ir.Call(shape, fn, tuple(args))
        return _folded(node, expr) if all(isinstance(a, ir.Const) for a in args) else expr  # exp(1) is a constant

    def _inline(self, node: ast.Call, definition: ast.NodeDef) -> ir.Expr:
        """A call of a ``function``: its body checked with the formals bound to the
        arguments' values (a function is a named expression, inlined)."""
        name = definition.name.id
        if name in self.scope.calling:
            raise CompileError(node.func.span, f"function '{name}' calls itself (through " + " -> ".join(self.scope.calling) + ")")
        if node.keywords:
            raise CompileError(node.keywords[0].span, f"function '{name}' takes no keyword arguments")
        formals = definition.formals
        if len(node.args) != len(formals):
            listed = ", ".join(f.name.id for f in formals) or "none"
            raise CompileError(
                node.span,
                f"function '{name}' takes {len(formals)} argument{'s' if len(formals) != 1 else ''} ({listed}), {len(node.args)} given",
            )
        values: dict = {}
        for formal, arg in zip(formals, node.args):
            value = self.check_any(arg)
            if formal.type is not None:
                _check_function_formal(formal, value, arg, name)
            values[formal.name.id] = value
        if not self.scope.calling:
            self.scope.inlined = [0, node.func.span, name]  # a fresh count for each outermost call
        self.scope.inlined[0] += 1
        if self.scope.inlined[0] > MAX_INLINED:
            _, outer, outer_name = self.scope.inlined
            raise CompileError(
                outer,
                f"this call of function '{outer_name}' expands to more than {MAX_INLINED:,} inlined function bodies"
                " (each call of a function is its body, inlined: a function that calls another twice doubles it);"
                " compute the shared part once, in a let",
            )
        scope = Scope(values, f"the body of function '{name}'", library=self.scope.library, constant=self.scope.constant)
        scope.calling = (*self.scope.calling, name)
        scope.inlined = self.scope.inlined
        checker = ExprChecker(scope)
        for let in definition.lets:
            values[let.name.id] = checker.check_any(let.expr)
        return checker.check(definition.body)

    def _history(self, node: ast.Call):
        fn = node.func.id
        if not self.scope.history:
            raise CompileError(node.func.span, f"'{fn}' can only be used in a node definition's body")
        if len(node.args) != 1 or node.keywords:
            raise CompileError(node.span, f"'{fn}' takes 1 argument")
        operand = self.check(node.args[0])
        for kind, name in ir.refs(operand):
            if kind == "param":
                raise NameMistake(
                    node.args[0].span,
                    f"'{fn}' over parameter '{name}': history operators may only read arguments and constants, "
                    "so that their values are features computed once per tick",
                )
        if any(isinstance(e, ir.History) for e in _all(operand)):
            raise CompileError(node.args[0].span, "history operators cannot be nested")
        h = ir.History(operand.shape, fn, operand, len(self.scope.slots))
        self.scope.slots.append(h)
        return h


_RANKS = {"real": 0, "vec": 1, "mat": 2}


def _check_function_formal(formal: ast.Formal, value, arg, fn: str) -> None:
    """A typed formal of a function: the argument's rank (and written sizes) must fit."""
    t = formal.type
    assert t is not None
    kind = t.name.id
    if kind == "array":
        if isinstance(value, DictValue):
            raise CompileError(
                arg.span, f"argument '{formal.name.id}' of function '{fn}' is an array, but this is a dictionary observation"
            )
        return
    if kind not in _RANKS:
        raise CompileError(
            t.name.span, f"unknown type '{kind}' for a function's argument; the types are real, vec, mat, array (or none: any value)"
        )
    if isinstance(value, DictValue) or len(value.shape) != _RANKS[kind]:
        what = "a dictionary observation" if isinstance(value, DictValue) else describe(value.shape)
        raise CompileError(arg.span, f"argument '{formal.name.id}' of function '{fn}' is {kind}, but this is {what}")
    for dim, n in zip(t.dims, value.shape):
        if isinstance(dim, ast.Number) and dim.value != n:
            raise CompileError(
                arg.span, f"argument '{formal.name.id}' of function '{fn}' is {kind}[…{dim.text}…], but this is {describe(value.shape)}"
            )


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


def constant(node, what: str, library: Library | None = None) -> np.ndarray:
    """A constant written in the source: a number or a (nested) vector of numbers, or an
    expression over the named constants and functions of ``library`` (default: the
    program being checked, where there is one)."""
    library = library if library is not None else LIBRARY.get()
    value = ExprChecker(Scope({}, what, functions=library is not None, library=library, constant=True)).check(node)
    if not isinstance(value, ir.Const):
        raise CompileError(node.span, f"{what} must be a constant")
    return np.asarray(value.value, dtype=np.float64)


# Functions whose argument, where it is a constant, must lie in their domain: a literal
# log(-1) or sqrt(-2) would only surface as a NaN in training.
DOMAINS = {
    "log": (lambda v: v > 0, "a positive argument"),
    "sqrt": (lambda v: v >= 0, "an argument of 0 or more"),
}


def _where_zero(value: ir.Const) -> str:
    v = np.asarray(value.value)
    if v.shape == ():
        return ""
    return f" at index {', '.join(map(str, np.argwhere(v == 0)[0]))}"
