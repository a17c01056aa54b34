"""Node definitions: checking a ``condition`` / ``action`` definition and instantiating it
for the argument shapes of a call site.

A definition is polymorphic in its arguments' sizes (``x: vec``; ``param w: vec[len(x)]``),
so it is type-checked once per distinct argument shape, at the first call that uses it.
"""

from __future__ import annotations

import math

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.nodes import NodeInstance, Normal, ParamSpec, Uniform, Value
from btc.runtime.task import ActionSpace

from . import ast
from ._exprs import LIBRARY, ExprChecker, NameMistake, Scope, constant, describe, number
from ._format import readable_array
from ._source import CompileError

TYPE_NAMES = ("real", "vec", "mat", "act", "prims")
MAX_ELEMENTS = 10_000_000  # a parameter or argument of a node at most (the graph's max_parameters default)


class NodeTemplate:
    def __init__(self, definition: ast.NodeDef, source_text: str, from_stdlib: bool):
        self.definition = definition
        self.source_text = source_text  # the definition as written, for self-contained output
        self.from_stdlib = from_stdlib
        self.library = LIBRARY.get()  # the program's constants and functions, for the body
        self._instances: dict = {}
        self._check_signature()

    @property
    def name(self) -> str:
        return self.definition.name.id

    @property
    def kind(self) -> str:
        return self.definition.kind

    @property
    def formal_names(self) -> list:
        return [f.name.id for f in self.definition.formals]

    @property
    def param_names(self) -> list:
        return [p.name.id for p in self.definition.params]

    def _check_signature(self) -> None:
        seen: dict = {}
        d = self.definition
        for item in [*d.formals, *d.params, *d.lets]:
            name = item.name
            if name.id in seen:
                raise CompileError(name.span, f"'{name.id}' is defined twice in node '{self.name}'")
            seen[name.id] = item
        for item in [*d.formals, *d.params]:
            if item.type is None:
                raise CompileError(item.span, f"argument '{item.name.id}' of node '{self.name}' needs a type, e.g. {item.name.id}: vec")
            if item.type.name.id not in TYPE_NAMES:
                raise CompileError(
                    item.type.name.span,
                    f"unknown type '{item.type.name.id}'; the types are " + ", ".join(TYPE_NAMES),
                )

    @property
    def used(self) -> bool:
        """Has a call instantiated it?"""
        return bool(self._instances)

    def check_names(self, action: ActionSpace) -> None:
        """For a definition nothing calls: its body checked at sample argument sizes (a
        vector of 4, a 4×4 matrix), reporting only the mistakes no sizes could excuse
        (:class:`NameMistake`: an unknown name or function, history over a parameter)."""
        sample = {"vec": (4,), "mat": (4, 4), "prims": (2, action.n)}
        try:
            shapes = []
            for f in self.definition.formals:
                shape = self.type_shape(f.type, {}, action, what=f"argument '{f.name.id}'", formal=True)
                shapes.append(sample[f.type.name.id] if shape is None else shape)
            self._instantiate(tuple(shapes), action)
        except NameMistake:
            raise
        except CompileError:
            pass  # a size mistake at the sample sizes says nothing of the sizes a call will give

    def instantiate(self, arg_shapes: tuple, action: ActionSpace) -> NodeInstance:
        key = (arg_shapes, action.n)
        inst = self._instances.get(key)
        if inst is None:
            try:
                inst = self._instantiate(arg_shapes, action)
            except CompileError as e:
                if not self._instances:
                    raise
                # the body checked at other argument shapes: say at which ones it fails
                at = ", ".join(f"{n}: {describe(s)}" for n, s in zip(self.formal_names, arg_shapes))
                raise CompileError(e.span, f"{e.message} (where '{self.name}' is called with {at})", e.path) from None
            self._instances[key] = inst
        return inst

    def _instantiate(self, arg_shapes: tuple, action: ActionSpace) -> NodeInstance:
        d = self.definition
        shapes = dict(zip(self.formal_names, arg_shapes))
        params = []
        for p in d.params:
            shape = self.type_shape(p.type, shapes, action, what=f"parameter '{p.name.id}'")
            params.append(ParamSpec(p.name.id, shape, self._init(p, shape)))
        values: dict[str, ir.Expr] = {name: ir.Ref(shape, name, "arg") for name, shape in shapes.items()}
        values.update({p.name: ir.Ref(p.shape, p.name, "param") for p in params})
        scope = Scope(values, f"the body of '{self.name}'", history=True, library=self.library)
        checker = ExprChecker(scope)
        for let in d.lets:
            values[let.name.id] = checker.check(let.expr)
        body = checker.check(d.body)
        if self.kind == "action" and body.shape == () and action.shape == (1,):
            body = ir.Stack((1,), (body,))  # a real is a one-component action
        if self.kind == "condition" and body.shape != ():
            raise CompileError(
                d.body.span,
                f"a condition returns a real score (it succeeds where the score is >= 0), but this is {describe(body.shape)}",
            )
        if self.kind == "action" and body.shape != action.shape:
            raise CompileError(
                d.body.span,
                f"an action returns the task's action type act = vec[{action.n}], but this is {describe(body.shape)}",
            )
        return NodeInstance(self.name, self.kind, tuple(shapes.items()), tuple(params), body, tuple(scope.slots), d.name.span)

    def type_shape(self, t: ast.TypeExpr, shapes: dict, action: ActionSpace, what: str, formal: bool = False):
        """The shape a type denotes; ``None`` for a formal's open size (``vec``, ``mat``)."""
        name = t.name.id
        dims = [self._dim(e, shapes, action) for e in t.dims]
        if name == "act":
            return (action.n,)
        if name == "prims":  # a matrix of primitive actions, one row each
            if not formal:
                raise CompileError(t.span, "'prims' is an argument type; a parameter cannot be one")
            return None
        expected = 1 if name == "vec" else 2
        if name == "real":
            if dims:
                raise CompileError(t.span, "'real' takes no size")
            return ()
        if not dims:
            if formal:
                return None
            size = "len(x)" if name == "vec" else "dim(act), len(x)"
            raise CompileError(t.span, f"{what} needs a size: write {name}[{size}]")
        if len(dims) != expected:
            raise CompileError(t.span, f"'{name}' takes {expected} size{'s' if expected > 1 else ''}, {len(dims)} given")
        if math.prod(dims) > MAX_ELEMENTS:
            raise CompileError(t.span, f"this {name} has {math.prod(dims):,} elements; a node's value is at most {MAX_ELEMENTS:,}")
        return tuple(dims)

    def _dim(self, e, shapes: dict, action: ActionSpace) -> int:
        if isinstance(e, ast.Number):
            v = number(e)
            if v != int(v) or v < 1:
                raise CompileError(e.span, "a size must be a whole number >= 1")
            return int(v)
        if isinstance(e, ast.Call) and e.func.id in ("len", "dim") and len(e.args) == 1 and isinstance(e.args[0], ast.Name):
            arg = e.args[0].id
            if e.func.id == "dim":
                if arg != "act":
                    raise CompileError(e.span, "dim() takes 'act', the task's action type")
                return action.n
            if arg not in shapes:
                raise CompileError(e.args[0].span, f"len() of '{arg}', which is not an argument of '{self.name}'")
            shape = shapes[arg]
            if not shape:
                raise CompileError(e.args[0].span, f"len() of '{arg}', which is a real")
            return shape[0]
        if isinstance(e, ast.Name) and self.library is not None and e.id in self.library.consts:
            held = np.asarray(self.library.consts[e.id].value, dtype=np.float64)
            if held.shape != () or held != int(held) or held < 1:
                raise CompileError(e.span, f"constant '{e.id}' is {readable_array(held)}: a size must be a whole number >= 1")
            return int(held)
        if isinstance(e, ast.BinOp) and e.op in "+-*":
            a, b = self._dim(e.lhs, shapes, action), self._dim(e.rhs, shapes, action)
            out = a + b if e.op == "+" else a - b if e.op == "-" else a * b
            if out < 1:
                raise CompileError(e.span, f"this size is {out}; sizes must be >= 1")
            return out
        raise CompileError(e.span, "a size is a whole number, a constant, len(argument), dim(act), or a sum or product of these")

    def _init(self, p: ast.ParamItem, shape: tuple):
        init = p.init
        if init is None:
            return Normal(0.0, 0.1)
        if isinstance(init, ast.ValueInit):
            value = constant(init.value, f"the initial value of '{p.name.id}'", self.library)
            try:
                np.broadcast_to(value, shape)
            except ValueError:
                raise CompileError(
                    init.value.span, f"initial value of shape {describe(value.shape)} does not fit {describe(shape)}"
                ) from None
            return Value(value)
        call = init.call
        fn = call.func.id
        if fn not in ("normal", "uniform") or len(call.args) != 2 or call.keywords:
            raise CompileError(call.span, "a random initialiser is normal(mean, std) or uniform(low, high)")
        a, b = (float(constant(arg, "an initialiser's argument", self.library)) for arg in call.args)
        if fn == "normal":
            if b < 0:
                raise CompileError(call.args[1].span, "a standard deviation must be >= 0")
            return Normal(a, b)
        if b < a:
            raise CompileError(call.span, "uniform(low, high) needs low <= high")
        return Uniform(a, b)
