"""Node calls checked against their definitions, and the tree nodes built from them."""

from __future__ import annotations

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.nodes import Value
from btc.runtime.task import Task
from btc.runtime.tree import Fallback, Leaf, Sequence

from . import ast
from ._exprs import LIBRARY, ExprChecker, Library, Scope, component_reads, constant, describe, suggest
from ._nodes import NodeTemplate
from ._source import CompileError

CONTROL_NAMES = ("seq", "fallback")


def call_site(call: ast.Call, task: Task, templates: dict):
    """A call of a defined node: its instance, its arguments (over the task's inputs) and
    the parameter values the call gives."""
    name = call.func.id
    template = templates.get(name)
    if template is None:
        library = LIBRARY.get()
        if library is not None and name in library.skill_names:
            raise CompileError(
                call.func.span,
                f"'{name}' is a skill, not a node: a skill's action is a value that an action node takes, e.g. "
                f"mix([{name}(...), …]) or an action of your own that returns it",
            )
        raise CompileError(call.func.span, f"unknown node '{name}'" + (suggest(name, list(templates) + list(CONTROL_NAMES)) or ""))
    formals = template.formal_names
    if len(call.args) > len(formals):
        listed = ", ".join(formals) or "none"
        raise CompileError(
            call.args[len(formals)].span,
            f"'{name}' takes {len(formals)} argument{'s' if len(formals) != 1 else ''} ({listed}), {len(call.args)} given",
        )
    bound = dict(zip(formals, call.args))
    given_params: dict = {}
    for kw in call.keywords:
        key = kw.name.id
        if key in bound or key in given_params:
            raise CompileError(kw.name.span, f"'{key}' is given twice")
        if key in formals:
            bound[key] = kw.value
        elif key in template.param_names:
            given_params[key] = kw
        else:
            options = formals + template.param_names
            listing = "; ".join(
                f"its {what}: {', '.join(names)}" for what, names in (("arguments", formals), ("parameters", template.param_names)) if names
            )
            raise CompileError(
                kw.name.span,
                f"'{name}' has no argument or parameter '{key}'" + (suggest(key, options) or f"; {listing}"),
            )
    for f in formals:
        if f not in bound:
            raise CompileError(call.span, f"missing argument '{f}' of '{name}'")
    scope_values = {i.name: ir.Ref(i.expr.shape, i.name, "input") for i in task.inputs}
    checker = ExprChecker(
        Scope(scope_values, f"an argument of '{name}' (arguments read the task's inputs)", components=component_reads(task.inputs))
    )
    args = {f: checker.check(bound[f]) for f in formals}
    shapes = {f: e.shape for f, e in args.items()}
    for formal in template.definition.formals:
        _check_formal(template, formal, args[formal.name.id], bound[formal.name.id], shapes, task)
    node = template.instantiate(tuple(shapes[f] for f in formals), task.action)
    params = {}
    for key, kw in given_params.items():
        spec = node.param(key)
        value = constant(kw.value, f"parameter '{key}' (a constant: numbers, constants and functions of them)", LIBRARY.get() or Library())
        try:
            params[key] = np.broadcast_to(value, spec.shape).astype(np.float64).copy()
        except ValueError:
            extra = ""
            if spec.shape == task.action.shape and template.definition.params and _is_act(template, key):
                n = task.action.n
                what = (
                    f"the task acts through {n} of {task.env_id}'s actions, its subset"
                    if task.action.discrete and task.action.env_actions
                    else f"{task.env_id} has {n} action{'s' if n != 1 else ''}"
                    if task.action.discrete
                    else f"{task.env_id}'s action has {task.action.n} component{'s' if task.action.n != 1 else ''}"
                )
                extra = f" ({what})"
            raise CompileError(
                kw.value.span,
                f"parameter '{key}' of '{name}' is {describe(spec.shape)}{extra}, but the value is {describe(value.shape)}",
            ) from None
    return node, args, params


def _check_formal(template, formal: ast.Formal, value: ir.Expr, src, shapes: dict, task: Task) -> None:
    t = formal.type
    assert t is not None  # a node's formals are typed (NodeTemplate checks it)
    want = template.type_shape(t, shapes, task.action, what=f"argument '{formal.name.id}'", formal=True)
    got = value.shape
    tname = t.name.id
    ok = {
        "real": got == (),
        "vec": len(got) == 1 and (want is None or got == want),
        "mat": len(got) == 2 and (want is None or got == want),
        "act": got == task.action.shape,
        "prims": len(got) == 2 and got[1] == task.action.n,
    }[tname]
    if not ok:
        expected = (
            describe(want) if want is not None else {"vec": "a vector", "mat": "a matrix", "prims": f"mat[k, {task.action.n}]"}[tname]
        )
        raise CompileError(src.span, f"argument '{formal.name.id}' of '{template.name}' is {expected}, but this is {describe(got)}")


def _is_act(template: NodeTemplate, key: str) -> bool:
    return any(p.name.id == key and p.type.name.id == "act" for p in template.definition.params)


def tree_node(node, task: Task, templates: dict):
    """A node of a tree block: seq/fallback with children, or a leaf whose every parameter has a value."""
    if isinstance(node, ast.Control):
        kind = node.kind.id
        if kind not in CONTROL_NAMES:
            raise CompileError(node.kind.span, f"unknown control node '{kind}'" + (suggest(kind, CONTROL_NAMES) or "; use seq or fallback"))
        children = [tree_node(c, task, templates) for c in node.children]
        return Sequence(children) if kind == "seq" else Fallback(children)
    if isinstance(node, ast.Call):
        if node.func.id in CONTROL_NAMES:
            raise CompileError(node.span, f"in a tree, write {node.func.id} {{ … }} with its children in braces")
        instance, args, params = call_site(node, task, templates)
        for spec in instance.params:
            if spec.name not in params:
                if isinstance(spec.init, Value):
                    params[spec.name] = np.broadcast_to(spec.init.value, spec.shape).astype(np.float64).copy()
                else:
                    raise CompileError(
                        node.span,
                        f"parameter '{spec.name}' of '{instance.name}' needs a value in a tree (it has no default): add {spec.name} = …",
                    )
        return Leaf(instance, args, params, where=node.span)
    raise CompileError(node.span, "expected a node call or seq { … } / fallback { … }")
