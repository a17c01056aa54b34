"""Trees → .bt text: the ``tree`` block btc writes and parses back, bit for bit."""

from __future__ import annotations

from btc.runtime import expr as ir
from btc.runtime.tree import CONTROL, Leaf, Tree, control_name

from ._format import exact, exact_array

INDENT = "    "


def tree_text(tree: Tree) -> str:
    lines = [f"tree {tree.name} {{"]
    _node(tree.root, 1, lines)
    lines.append("}")
    return "\n".join(lines) + "\n"


def _node(node, level: int, lines: list) -> None:
    pad = INDENT * level
    if isinstance(node, CONTROL):
        lines.append(f"{pad}{control_name(node)} {{")
        for child in node.children:
            _node(child, level + 1, lines)
        lines.append(pad + "}")
    else:
        lines.append(pad + call_text(node))


def call_text(leaf: Leaf, number=exact_array) -> str:
    """``pid(s, [1, 0, 0], kp = [[…]], …)``; ``number`` prints the parameter values
    (exactly, so that the text parses back to the same tree, unless told otherwise)."""
    values = {p.name: leaf.params[p.name] for p in leaf.node.params if p.name in leaf.params}
    return call_string(leaf.node.name, leaf.args, values, number)


def call_string(name: str, args: dict, values: dict, number=exact_array) -> str:
    """A node call as the language writes it: the arguments, then ``param = value``."""
    parts = [expr_text(e) for e in args.values()] + [f"{k} = {number(v)}" for k, v in values.items()]
    return f"{name}({', '.join(parts)})"


def expr_text(e: ir.Expr) -> str:
    if isinstance(e, ir.Const):
        return exact_array(e.value)
    if isinstance(e, ir.Ref):
        return e.name
    if isinstance(e, ir.BinOp):
        return f"{_operand(e.lhs)} {e.op} {_operand(e.rhs)}"
    if isinstance(e, ir.Neg):
        return f"-{_operand(e.operand)}"
    if isinstance(e, ir.Index):
        return f"{_operand(e.base)}[{e.index}]"
    if isinstance(e, ir.Slice):
        return f"{_operand(e.base)}[{e.start}:{e.stop}]"
    if isinstance(e, ir.Stack):
        return "[" + ", ".join(expr_text(i) for i in e.items) + "]"
    if isinstance(e, ir.Call):
        return f"{e.fn}(" + ", ".join(expr_text(a) for a in e.args) + ")"
    if isinstance(e, ir.History):
        return f"{e.op}({expr_text(e.operand)})"
    if isinstance(e, ir.Skill):
        return f"{e.name}({expr_text(e.arg)})"
    raise TypeError(type(e))


def _operand(e: ir.Expr) -> str:
    text = expr_text(e)
    if isinstance(e, (ir.BinOp, ir.Neg)) or (isinstance(e, ir.Const) and text.startswith("-")):
        return f"({text})"
    return text


def program_text(task_text: str, node_texts: list, tree: Tree, header: str = "") -> str:
    """A self-contained file: the task, the user's own node definitions, the tree."""
    parts = [header.rstrip() + "\n"] if header else []
    parts.append(task_text.rstrip() + "\n")
    parts += [text.rstrip() + "\n" for text in node_texts]
    parts.append(tree_text(tree))
    return "\n".join(parts)


__all__ = ["tree_text", "call_text", "expr_text", "program_text", "exact"]
