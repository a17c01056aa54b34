"""Trees for people: a unicode tree with conditions as formulas over the inputs' names
and actions by name where the task declares them."""

from __future__ import annotations

import numpy as np

from btc.runtime.expr import refs
from btc.runtime.tree import CONTROL, Fallback, Leaf, Tree

from ._format import readable, readable_array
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
    return "zero action" if not np.any(task.action.default_value()) else "act [" + ", ".join(readable(v) for v in task.action.default_value()) + "]"


def _components(task) -> list:
    """(input name, index or None, display name) for every input component."""
    out = []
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


def affine_formula(leaf: Leaf, task) -> str | None:
    """``3.10·pole_angle + 0.80·pole_vel + 0.01`` when the score is affine in the inputs
    (checked numerically at random points), else None."""
    if _reads_history(leaf):
        return None
    comps = _components(task)
    zero = {i.name: np.zeros(i.expr.shape) for i in task.inputs}
    try:
        with np.errstate(all="ignore"):
            b = float(_value(leaf, zero))
            coefs = []
            for name, idx, _ in comps:
                probe = {k: v.copy() for k, v in zero.items()}
                if idx is None:
                    probe[name] = np.asarray(1.0)
                else:
                    probe[name][idx] = 1.0
                coefs.append(float(_value(leaf, probe)) - b)
            rng = np.random.default_rng(0)
            for _ in range(3):
                point = {i.name: rng.normal(size=i.expr.shape) for i in task.inputs}
                flat = [point[n] if i is None else point[n][i] for n, i, _ in comps]
                predicted = b + float(np.dot(coefs, flat))
                actual = float(_value(leaf, point))
                if not np.isfinite(actual) or abs(actual - predicted) > 1e-6 * (1 + abs(actual)):
                    return None
    except (ValueError, FloatingPointError):
        return None
    terms = [(c, display) for c, (_, _, display) in zip(coefs, comps) if c != 0]
    if not terms:
        return readable(b)
    text = ""
    for k, (c, display) in enumerate(terms):
        mag = readable(abs(c))
        if k == 0:
            text = ("-" if c < 0 else "") + f"{mag}·{display}"
        else:
            text += (" - " if c < 0 else " + ") + f"{mag}·{display}"
    if b != 0:
        text += (" - " if b < 0 else " + ") + readable(abs(b))
    return text


def action_label(leaf: Leaf, task) -> str:
    constant = not any(kind in ("arg",) for kind, _ in refs(leaf.node.body)) and not _reads_history(leaf)
    if not constant:
        return call_text(leaf, readable_array)
    value = _value(leaf, {})
    if task.action.discrete:
        return task.action.name_of(int(np.argmax(value)))
    clipped = np.clip(value, task.action.low, task.action.high)
    names = task.action.names
    if names:
        return ", ".join(f"{n} = {readable(v)}" for n, v in zip(names, clipped))
    return "act [" + ", ".join(readable(v) for v in clipped) + "]"


__all__ = ["show_text", "label"]
