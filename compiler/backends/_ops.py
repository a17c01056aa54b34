"""Lowering a discrete tree for the code generators: straight-line ops and a control
skeleton, so that each backend only says how one op is written in its language.

What one tick does, in every backend (runtime/tick.py and runtime/features.py are the
reference):

1. the task inputs from ``obs`` (``input_ops``), then every call site's history operand
   (``prelude``);
2. the history update: ``integral`` adds the operand to its accumulator, ``prev`` hands
   out the stored value and stores the operand.  A NaN in the stored value means "no
   history" (that is how reset marks it, as HistoryFeatures does), so the first tick of
   an episode takes the operand itself;
3. the control skeleton, depth first: a condition computes its score (success where it
   is ≥ 0), an action computes its value and ends the tick — the first action that runs
   is the tick's action and nothing after it can be observed (conditions have no side
   effects), so siblings after a node that always acts are dropped;
4. no action ran: the task's default action.

An :class:`Op` computes one IR expression node into a fresh variable from operand
variables.  Shared subexpressions (a ``let`` used twice, an argument read twice) are the
same Python object in the IR, so they are computed once.  Constants and parameters are
hoisted into ``Lowered.consts``; a variable's name says what it is: ``obs``, ``in_<name>``
(an input that is more than a reference), ``t<k>`` (a temporary), ``f<site>_<slot>`` (a
history feature's value this tick, kept in state slot ``h<site>_<slot>``), ``k<k>`` (a constant) and
``p<site>_<param>`` (a parameter of call site ``site``).

A skill call (``forward(x)``) is one op like any other; the skill's frozen policy is in
``Lowered.skills``, once per skill however many call sites call it, so each backend
writes its weights and its MLP once per generated module and a call per op.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.skills import OBS_CLIP, OBS_EPS
from btc.runtime.tree import Fallback, Leaf, Sequence

from .._print import call_text

if TYPE_CHECKING:
    from btc.runtime.task import Task


def _f64(value) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


def size(shape: tuple) -> int:
    return int(np.prod(shape)) if shape else 1


@dataclass(frozen=True, eq=False)
class Op:
    var: str
    expr: ir.Expr  # the node computed; its fields (op, fn, index, …) say how
    args: tuple  # operand variable names, in ir.children order


@dataclass(eq=False)
class Feature:
    var: str  # this tick's feature value
    state: str  # the state slot
    op: str  # "integral" | "prev"
    shape: tuple
    operand: str  # variable holding this tick's operand (computed in the prelude)
    site: int
    slot: int


@dataclass(eq=False)
class Cond:
    site: int
    label: str  # the call as .bt text, for comments
    ops: list
    score: str


@dataclass(eq=False)
class Act:
    site: int
    label: str
    ops: list
    value: str


@dataclass(eq=False)
class Control:
    kind: str  # "seq" | "fallback"
    children: list


@dataclass(frozen=True, eq=False)
class SkillWeights:
    """A skill's frozen policy as every backend computes it (SkillNet.apply is the
    reference): ``z = clip((x - mean) / std, -clip, clip)``, then each layer ``W z + b``
    with tanh between the layers, the last layer's output clipped to ``[low, high]``."""

    name: str
    in_shape: tuple  # () where the skill reads a real, else (in,)
    mean: np.ndarray  # [in]
    std: np.ndarray  # [in]: sqrt(obs_var + eps), the interpreter's very numbers
    layers: tuple  # ((W [out, in], b [out]), …): PyTorch's layout
    low: np.ndarray  # [n_act]
    high: np.ndarray
    clip: float
    STD_NOTE = f"sqrt(obs_var + {OBS_EPS:g})"  # for comments beside std

    @staticmethod
    def of(name: str, net) -> SkillWeights:
        """From a :class:`btc.runtime.skills.SkillNet`."""
        layers = tuple((_f64(w), _f64(b)) for w, b in net.layers)
        return SkillWeights(name, tuple(net.in_shape), _f64(net.obs_mean), net.std(), layers, _f64(net.low), _f64(net.high), OBS_CLIP)

    @property
    def widths(self) -> tuple:
        """The input's size, then each layer's output size."""
        return (self.mean.size, *(b.size for _, b in self.layers))

    @property
    def summary(self) -> str:
        """For comments: ``mlp(16, 16) on vec[3], acting vec[1]``."""
        hidden = ", ".join(str(n) for n in self.widths[1:-1])
        reads = "a real" if self.in_shape == () else f"vec[{self.widths[0]}]"
        return f"mlp({hidden}) on {reads}, acting vec[{self.widths[-1]}]"


@dataclass(eq=False)
class Lowered:
    task: Task
    tree_name: str
    consts: dict  # variable -> np.ndarray (constants and parameters)
    params: dict  # variable -> (site, parameter name), for the parameters among consts
    shapes: dict  # variable -> static shape, for every variable
    input_ops: list  # ops computing the inputs that something reads
    prelude: list  # ops computing the history operands
    inputs: dict  # input name -> variable
    features: list
    root: Cond | Act | Control | None  # None where no tick runs an action or reads a status
    skills: dict  # skill name -> SkillWeights, for the skills the ops call

    def is_scalar_const(self, var: str) -> bool:
        return var in self.consts and self.shapes[var] == () and var not in self.params


class _Block:
    """Ops of one straight-line block; reads what its parent block computed.

    Subexpressions are shared twice over: the same IR object is one variable, and so is
    the same operation on the same operand variables (``x[0]`` written twice)."""

    def __init__(self, lowering: _Lowering, parent: _Block | None = None):
        self.lowering = lowering
        self.parent = parent
        self.ops: list = []
        self.memo: dict = {}  # id(expr) -> (expr, var); the expr is kept so its id stays unique
        self.structural: dict = {}  # (kind, fields, operand vars) -> var

    def _find(self, table: str, key):
        block: _Block | None = self
        while block is not None:
            hit = getattr(block, table).get(key)
            if hit is not None:
                return hit
            block = block.parent
        return None

    def var(self, e: ir.Expr, env: dict, name: str | None = None) -> str:
        """The variable holding ``e``; ``env`` maps ("input"|"param"|"obs", name) and
        ("history", slot) to variables; ``name`` names a new op's variable."""
        hit = self._find("memo", id(e))
        if hit is not None:
            return hit[1]
        low = self.lowering
        if isinstance(e, ir.Ref):
            var = env[e.kind, e.name]
        elif isinstance(e, ir.History):
            var = env["history", e.slot]
        elif isinstance(e, ir.Const):
            var = low.const(np.asarray(e.value, dtype=np.float64))
        else:
            args = tuple(self.var(c, env) for c in ir.children(e))
            key = (type(e).__name__, _fields(e), args)
            var = self._find("structural", key)
            if var is None:
                var = low.name(name, e.shape) if name else low.fresh("t", e.shape)
                self.ops.append(Op(var, e, args))
                self.structural[key] = var
        self.memo[id(e)] = (e, var)
        return var


def _fields(e: ir.Expr) -> tuple:
    """An expression node's own fields (not its operands)."""
    return tuple((k, v) for k, v in vars(e).items() if not isinstance(v, (ir.Expr, tuple)) or k in ("shape", "items"))


def substitute(expr: ir.Expr, env: dict, memo: dict | None = None) -> ir.Expr:
    """ir.substitute that keeps shared subexpressions shared (a ``let`` read twice stays
    one object, so it is computed once)."""
    memo = {} if memo is None else memo
    hit = memo.get(id(expr))
    if hit is not None:
        return hit[1]
    if isinstance(expr, ir.Ref) and expr.kind == "arg":
        out = env[expr.name]
    else:
        kids = ir.children(expr)
        new = tuple(substitute(k, env, memo) for k in kids)
        out = expr if all(a is b for a, b in zip(kids, new)) else _rebuild(expr, new)
    memo[id(expr)] = (expr, out)
    return out


def _rebuild(e: ir.Expr, kids: tuple) -> ir.Expr:
    if isinstance(e, ir.BinOp):
        return ir.BinOp(e.shape, e.op, *kids)
    if isinstance(e, ir.Neg):
        return ir.Neg(e.shape, *kids)
    if isinstance(e, ir.History):
        return ir.History(e.shape, e.op, kids[0], e.slot)
    if isinstance(e, ir.Index):
        return ir.Index(e.shape, kids[0], e.index)
    if isinstance(e, ir.Slice):
        return ir.Slice(e.shape, kids[0], e.start, e.stop)
    if isinstance(e, ir.Subscript):
        return ir.Subscript(e.shape, kids[0], e.items)
    if isinstance(e, ir.Reshape):
        return ir.Reshape(e.shape, kids[0])
    if isinstance(e, ir.Stack):
        return ir.Stack(e.shape, kids)
    if isinstance(e, ir.Call):
        return ir.Call(e.shape, e.fn, kids)
    if isinstance(e, ir.Skill):
        return ir.Skill(e.shape, e.name, kids[0], e.net)
    raise TypeError(f"cannot substitute into {type(e).__name__}")


class _Lowering:
    def __init__(self, task, name: str):
        self.task = task
        self.tree_name = name
        self.consts: dict = {}
        self.const_vars: dict = {}
        self.params: dict = {}
        self.shapes: dict = {"obs": tuple(task.obs_shape)}
        self.counts: dict = {}

    def fresh(self, prefix: str, shape: tuple) -> str:
        k = self.counts.get(prefix, 0)
        self.counts[prefix] = k + 1
        var = f"{prefix}{k}"
        self.shapes[var] = tuple(shape)
        return var

    def const(self, value: np.ndarray) -> str:
        """One variable per distinct constant (bit for bit, shape included)."""
        key = (value.shape, value.tobytes())
        var = self.const_vars.get(key)
        if var is None:
            var = self.const_vars[key] = self.fresh("k", value.shape)
            self.consts[var] = value
        return var

    def name(self, var: str, shape: tuple) -> str:
        self.shapes[var] = tuple(shape)
        return var

    def inputs(self, prelude: _Block, env: dict) -> dict:
        """Every task input into ``prelude``; returns input name -> variable."""
        env["obs", "obs"] = "obs"
        inputs = {}
        for inp in self.task.inputs:
            inputs[inp.name] = env["input", inp.name] = prelude.var(inp.expr, env, f"in_{inp.name}")
        return inputs

    def lower(self, root, prune: bool = True) -> Lowered:
        prelude = _Block(self)
        env: dict[tuple, str] = {}
        inputs = self.inputs(prelude, env)
        n_input_ops = len(prelude.ops)
        prelude.structural.clear()  # the rest reads inputs by name only (BT.CPP computes them apart)
        sites = _leaves(root)
        skeleton = self._node(root, prelude, env, 0)
        if prune:
            skeleton = _prune(skeleton, needed=False)
        features = []
        for step in walk_steps(skeleton):
            leaf = sites[step.site]
            for h in leaf.node.histories:
                operand = prelude.var(substitute(h.operand, leaf.args), env)
                var, state = _feature_names(step.site, h.slot)
                self.name(var, h.shape), self.name(state, h.shape)
                features.append(Feature(var, state, h.op, tuple(h.shape), operand, step.site, h.slot))
        used = {f.operand for f in features}
        for step in walk_steps(skeleton):
            used.update(_reads(step.ops) | {step.score if isinstance(step, Cond) else step.value})
        kept = []
        for k in reversed(range(len(prelude.ops))):  # drop what no tick can read
            op = prelude.ops[k]
            if op.var in used:
                kept.append((k, op))
                used.update(op.args)
        kept.reverse()
        steps = [op for step in walk_steps(skeleton) for op in step.ops]
        return Lowered(
            self.task,
            self.tree_name,
            self.consts,
            self.params,
            self.shapes,
            [op for k, op in kept if k < n_input_ops],
            [op for k, op in kept if k >= n_input_ops],
            inputs,
            features,
            skeleton,
            _skills([op for _, op in kept] + steps),
        )

    def _node(self, node, prelude, env, first_site: int):
        """Lower ``node``, whose first leaf is call site ``first_site``."""
        if isinstance(node, (Sequence, Fallback)):
            children, site = [], first_site
            for child in node.children:
                lowered = self._node(child, prelude, env, site)
                children.append(lowered)
                site += len(_leaves(child))
                if _acts_always(child):
                    break
            return Control("seq" if isinstance(node, Sequence) else "fallback", children)
        if not isinstance(node, Leaf):
            raise TypeError(f"cannot generate code for tree node {type(node).__name__}")
        site = first_site
        local = dict(env)
        for spec in node.node.params:
            var = self.name(f"p{site}_{spec.name}", spec.shape)
            self.consts[var] = np.asarray(node.params[spec.name], dtype=np.float64).reshape(spec.shape)
            self.params[var] = (site, spec.name)
            local["param", spec.name] = var
        for h in node.node.histories:
            local["history", h.slot] = _feature_names(site, h.slot)[0]
        block = _Block(self, prelude)
        result = block.var(substitute(node.node.body, node.args), local)
        label = call_text(node)
        if node.kind == "condition":
            return Cond(site, label, block.ops, result)
        return Act(site, label, block.ops, result)


def _feature_names(site: int, slot: int) -> tuple:
    return f"f{site}_{slot}", f"h{site}_{slot}"


def _prune(step, needed: bool):
    """Drop the conditions whose status nothing reads: the tail of a node whose own status
    is not needed (the root's never is).  A condition is pure, so this changes nothing
    but the work done, and leaves no computed-but-unread status in the generated code.
    Returns None where nothing is left."""
    if isinstance(step, Cond):
        return step if needed else None
    if isinstance(step, Act):
        return step
    kept: list = []
    for child in reversed(step.children):
        pruned = _prune(child, needed if not kept else True)
        if pruned is not None:
            kept.append(pruned)
    return Control(step.kind, kept[::-1]) if kept else None


def _acts_always(node) -> bool:
    """Whether a tree node ends every tick that reaches it (conservatively: its first
    leaf is an action)."""
    if isinstance(node, Leaf):
        return node.kind == "action"
    return _acts_always(node.children[0])


def _skills(ops) -> dict:
    """The skills that ``ops`` call: name -> SkillWeights, in the order of first call."""
    out: dict = {}
    for op in ops:
        if isinstance(op.expr, ir.Skill) and op.expr.name not in out:
            out[op.expr.name] = SkillWeights.of(op.expr.name, op.expr.net)
    return out


def _reads(ops) -> set:
    return {a for op in ops for a in op.args}


def _leaves(node) -> list:
    if isinstance(node, (Sequence, Fallback)):
        return [leaf for child in node.children for leaf in _leaves(child)]
    return [node]


def lower_tree(task, tree, name: str | None = None) -> Lowered:
    """Lower ``tree`` (a runtime Tree) of ``task`` for code generation."""
    return _Lowering(task, name or tree.name).lower(tree.root)


def lower_leaf(task, leaf: Leaf) -> Lowered:
    """One call site on its own (as call site 0, its status kept), for backends that
    generate a node type per call signature."""
    return _Lowering(task, leaf.node.name).lower(leaf, prune=False)


def lower_inputs(task) -> Lowered:
    """Just the task's inputs, every one of them (no tree)."""
    low = _Lowering(task, task.name)
    prelude = _Block(low)
    inputs = low.inputs(prelude, {})
    return Lowered(task, task.name, low.consts, {}, low.shapes, prelude.ops, [], inputs, [], None, _skills(prelude.ops))


def walk_steps(step):
    """Every Cond and Act of a skeleton, in tick order."""
    if step is None:
        return
    if isinstance(step, Control):
        for child in step.children:
            yield from walk_steps(child)
    else:
        yield step


__all__ = [
    "Op",
    "Feature",
    "Cond",
    "Act",
    "Control",
    "Lowered",
    "SkillWeights",
    "lower_tree",
    "lower_leaf",
    "lower_inputs",
    "size",
    "walk_steps",
]
