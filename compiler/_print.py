"""Trees → .bt text: the ``tree`` block btc writes and parses back, bit for bit."""

from __future__ import annotations

from btc.runtime import expr as ir
from btc.runtime.tree import CONTROL, Leaf, Tree, control_name

from ._format import exact, exact_array

INDENT = "    "
LONG = 1000  # a leaf whose call is longer prints one parameter a line, ...
WIDTH = 100  # ... its numbers wrapped at this width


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
        text = call_text(node)
        lines.extend([pad + text] if len(pad + text) <= LONG or not _values(node) else _long_call(node, pad))


def _long_call(leaf: Leaf, pad: str) -> list[str]:
    """A call too long for one line (a ``linear(x)`` over hundreds of inputs prints a
    matrix of thousands of numbers, and the parser takes lines of 10,000 characters at
    most): its arguments on the first line, then each parameter, its numbers wrapped
    at the commas between them (whitespace inside brackets means nothing)."""
    values = _values(leaf)
    lines = [f"{pad}{leaf.node.name}(" + "".join(f"{expr_text(e)}, " for e in leaf.args.values()).rstrip()]
    for i, (name, value) in enumerate(values.items()):
        lines += _wrapped(f"{name} = {exact_array(value)}" + (")" if i == len(values) - 1 else ","), pad + INDENT)
    return lines


def _wrapped(text: str, pad: str) -> list[str]:
    """``text`` (numbers, brackets and commas) broken after commas into lines of at most
    :data:`WIDTH` characters where its numbers allow, the later ones indented once more."""
    first, *rest = text.split(", ")
    lines, line = [], pad + first
    for piece in rest:
        if len(line) + 2 + len(piece) >= WIDTH:  # room for the comma a break adds
            lines.append(line + ",")
            line = pad + INDENT + piece
        else:
            line += ", " + piece
    return lines + [line]


def _values(leaf: Leaf) -> dict:
    """The leaf's parameter values, in its node's order."""
    return {p.name: leaf.params[p.name] for p in leaf.node.params if p.name in leaf.params}


def call_text(leaf: Leaf, number=exact_array) -> str:
    """``pid(s, [1, 0, 0], kp = [[…]], …)``; ``number`` prints the parameter values
    (exactly, so that the text parses back to the same tree, unless told otherwise)."""
    return call_string(leaf.node.name, leaf.args, _values(leaf), number)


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
