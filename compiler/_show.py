"""Trees for people: a unicode tree with conditions as formulas over the inputs' names
and actions by name where the task declares them."""

from __future__ import annotations

import numpy as np

from btc.runtime.expr import COMPARISONS, BinOp, Call, Const, Index, Neg, Ref, Reshape, Slice, Stack, Subscript, children, refs
from btc.runtime.tree import CONTROL, Fallback, Leaf, Tree

from ._format import array_text, readable, readable_array
from ._print import call_text


def show_text(tree: Tree, task) -> str:
    lines = [f"{tree.name} (a tick that runs no action: {default_label(task)})"]
    _walk(tree.root, task, "", True, lines, root=True)
    return "\n".join(lines) + "\n"


def _walk(node, task, prefix: str, last: bool, lines: list, root: bool = False) -> None:
    branch = "" if root else ("└── " if last else "├── ")
    lines.append(prefix + branch + label(node, task))
    if isinstance(node, CONTROL):
        child_prefix = prefix + ("" if root else ("    " if last else "│   "))
        for i, child in enumerate(node.children):
            _walk(child, task, child_prefix, i == len(node.children) - 1, lines)


def label(node, task) -> str:
    if isinstance(node, Fallback):
        return "? fallback"
    if isinstance(node, CONTROL):
        return "→ seq"
    if node.kind == "condition":
        formula = affine_formula(node, task)
        return (formula if formula else call_text(node, readable_array)) + " ≥ 0"
    return action_label(node, task)


def default_label(task) -> str:
    if task.action.discrete:
        return task.action.name_of(task.action.default)
    return (
        "zero action"
        if not np.any(task.action.default_value())
        else "act [" + ", ".join(readable(v) for v in task.action.default_value()) + "]"
    )


def _components(task) -> list:
    """(input name, index or None, display name) for every input component."""
    out: list[tuple[str, int | None, str]] = []
    for inp in task.inputs:
        if not inp.expr.shape:
            out.append((inp.name, None, inp.name))
            continue
        for i in range(inp.expr.shape[0]):
            name = inp.components[i] if inp.components else f"{inp.name}[{i}]"
            out.append((inp.name, i, name))
    return out


def _reads_history(leaf: Leaf) -> bool:
    return bool(leaf.node.histories)


def _value(leaf: Leaf, inputs: dict):
    from btc.runtime.expr import evaluate

    args = {name: evaluate(e, inputs) for name, e in leaf.args.items()}
    return np.asarray(leaf.node.evaluate(args, leaf.params, {}), dtype=np.float64)


def _depends(e, kinds: tuple) -> bool:
    return isinstance(e, Ref) and e.kind in kinds or any(_depends(c, kinds) for c in children(e))


def _linear(e, kinds: tuple) -> bool:
    """Whether ``e`` is affine in the references of ``kinds`` by its form: sums,
    differences, products and quotients by what does not read them, indexing, stacking,
    sum and dot; anything else of them (a comparison, abs, min, …) is not, whatever
    values it was probed at (``(x[0] == k) - 0.5`` is -0.5 at every probe near 0)."""
    if isinstance(e, (Const, Ref)) or not _depends(e, kinds):
        return True
    if isinstance(e, (Neg, Index, Slice, Subscript, Reshape)):
        return _linear(children(e)[0], kinds)
    if isinstance(e, Stack):
        return all(_linear(c, kinds) for c in e.items)
    if isinstance(e, BinOp):
        if e.op in ("+", "-"):
            return _linear(e.lhs, kinds) and _linear(e.rhs, kinds)
        if e.op in ("*", "@"):
            return (not _depends(e.lhs, kinds) and _linear(e.rhs, kinds)) or (not _depends(e.rhs, kinds) and _linear(e.lhs, kinds))
        if e.op == "/":
            return not _depends(e.rhs, kinds) and _linear(e.lhs, kinds)
        assert e.op in COMPARISONS
        return False
    if isinstance(e, Call) and e.fn in ("sum", "mean"):
        return _linear(e.args[0], kinds)
    if isinstance(e, Call) and e.fn == "dot":
        a, b = e.args
        return (not _depends(a, kinds) and _linear(b, kinds)) or (not _depends(b, kinds) and _linear(a, kinds))
    return False


def _affine(leaf: Leaf, task):
    """(b, coefs) with the node's value ``b + coefs @ components`` (``coefs`` one row per
    output component) when the value is affine in the inputs (by the form of its body and
    arguments, :func:`_linear`, then checked numerically at random points), else None."""
    if _reads_history(leaf):
        return None
    if not _linear(leaf.node.body, ("arg",)) or not all(_linear(a, ("input", "obs")) for a in leaf.args.values()):
        return None
    comps = _components(task)
    zero = {i.name: np.zeros(i.expr.shape) for i in task.inputs}
    try:
        with np.errstate(all="ignore"):
            b = np.atleast_1d(_value(leaf, zero))
            columns = []
            for name, idx, _ in comps:
                probe = {k: v.copy() for k, v in zero.items()}
                if idx is None:
                    probe[name] = np.asarray(1.0)
                else:
                    probe[name][idx] = 1.0
                columns.append(np.atleast_1d(_value(leaf, probe)) - b)
            coefs = np.stack(columns, axis=1) if columns else np.zeros((b.size, 0))
            rng = np.random.default_rng(0)
            for _ in range(3):
                point = {i.name: rng.normal(size=i.expr.shape) for i in task.inputs}
                flat = np.array([point[n] if i is None else point[n][i] for n, i, _ in comps], dtype=np.float64)
                predicted = b + coefs @ flat
                actual = np.atleast_1d(_value(leaf, point))
                if actual.shape != predicted.shape or not np.all(np.isfinite(actual)):
                    return None
                if np.any(np.abs(actual - predicted) > 1e-6 * (1 + np.abs(actual))):
                    return None
    except (ValueError, FloatingPointError):
        return None
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(coefs))):
        return None
    return b, coefs


def _sum_text(terms, constant: float = 0.0) -> str:
    """``3.10·pole_angle - 0.80·pole_vel + 0.01`` from (coefficient, name) pairs (zero
    coefficients left out) and a constant."""
    text = ""
    for c, name in terms:
        if c == 0:
            continue
        mag = f"{readable(abs(c))}·{name}"
        if not text:
            text = ("-" if c < 0 else "") + mag
        else:
            text += (" - " if c < 0 else " + ") + mag
    if not text:
        return readable(constant)
    if constant != 0:
        text += (" - " if constant < 0 else " + ") + readable(abs(constant))
    return text


def affine_formula(leaf: Leaf, task) -> str | None:
    """``3.10·pole_angle + 0.80·pole_vel + 0.01`` when the score is affine in the inputs
    (checked numerically at random points), else None."""
    found = _affine(leaf, task)
    if found is None or found[0].size != 1:
        return None
    b, coefs = found
    names = [display for _, _, display in _components(task)]
    return _sum_text(zip(coefs[0], names), float(b[0]))


def _assignments(task, formulas: list) -> str:
    """One formula per action component: ``torque = …`` (joined by "; "), or for a
    discrete task the logits whose largest picks the action."""
    if task.action.discrete:
        names = [task.action.name_of(i) for i in range(len(formulas))]
        return "argmax(" + ", ".join(f"{n}: {f}" for n, f in zip(names, formulas)) + ")"
    names = task.action.names or (["act"] if len(formulas) == 1 else [f"act[{i}]" for i in range(len(formulas))])
    return "; ".join(f"{n} = {f}" for n, f in zip(names, formulas))


# stdlib/nodes.bt's pid, as the expression printer spells its body
_PID_BODY = "((kp @ (goal - s)) + (ki @ integral(goal - s))) + (kd @ (prev(s) - s))"


def pid_formula(leaf: Leaf, task) -> str | None:
    """``PID(e = [1, 0, 0] - s): torque = -2.00·e.cos_theta + 0.50·Δe.sin_theta + …`` for
    the standard library's pid: kp·e + ki·Σe + kd·Δe with e = goal - s, Σe the sum of e
    over the episode's ticks so far (this one included) and Δe its change since the last
    tick (0 at the first); other pids (a goal that reads the inputs) are shown as calls."""
    from ._print import expr_text

    if leaf.node.name != "pid" or expr_text(leaf.node.body) != _PID_BODY:
        return None
    s, goal = leaf.args["s"], leaf.args["goal"]
    if not hasattr(goal, "value"):  # Δe is prev(s) - s only for a constant goal
        return None
    n = s.shape[0]
    names = None
    if getattr(s, "kind", None) == "input":
        inp = next((i for i in task.inputs if i.name == s.name), None)
        if inp is not None and inp.components:
            names = list(inp.components)
    names = names or [f"{expr_text(s)}[{i}]" for i in range(n)]
    goal_text = array_text(goal.value, lambda v: str(int(v)) if float(v).is_integer() else readable(v))
    kp, ki, kd = (np.asarray(leaf.params[k], dtype=np.float64).reshape(-1, n) for k in ("kp", "ki", "kd"))
    formulas = []
    for j in range(kp.shape[0]):
        terms = [(kp[j, i], f"e.{names[i]}") for i in range(n)]
        terms += [(ki[j, i], f"Σe.{names[i]}") for i in range(n)]
        terms += [(kd[j, i], f"Δe.{names[i]}") for i in range(n)]
        formulas.append(_sum_text(terms))
    return f"PID(e = {goal_text} - {expr_text(s)}): " + _assignments(task, formulas)


def action_label(leaf: Leaf, task) -> str:
    constant = not any(kind in ("arg",) for kind, _ in refs(leaf.node.body)) and not _reads_history(leaf)
    if not constant:
        formula = pid_formula(leaf, task)
        if formula is not None:
            return formula
        found = _affine(leaf, task)
        if found is None:
            return call_text(leaf, readable_array)
        b, coefs = found
        names = [display for _, _, display in _components(task)]
        return _assignments(task, [_sum_text(zip(row, names), float(c)) for row, c in zip(coefs, b)])
    value = _value(leaf, {i.name: np.zeros(i.expr.shape) for i in task.inputs})  # arguments its body does not read
    if task.action.discrete:
        return task.action.name_of(int(np.argmax(value)))
    clipped = np.clip(value, task.action.low, task.action.high)
    names = task.action.names
    if names:
        return ", ".join(f"{n} = {readable(v)}" for n, v in zip(names, clipped))
    return "act [" + ", ".join(readable(v) for v in clipped) + "]"


__all__ = ["show_text", "label"]
