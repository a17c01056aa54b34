"""The .bt syntax tree: plain dataclasses, each with the span it was parsed from."""

from __future__ import annotations

from dataclasses import dataclass, field

from ._source import Span


@dataclass
class Node:
    span: Span = field(repr=False, compare=False)


# ---- expressions --------------------------------------------------------------------


@dataclass
class Number(Node):
    value: float
    text: str


@dataclass
class String(Node):
    value: str


@dataclass
class Name(Node):
    id: str


@dataclass
class Keyword(Node):
    name: Name
    value: Node


@dataclass
class Call(Node):
    func: Name
    args: list
    keywords: list


@dataclass
class BinOp(Node):
    op: str  # + - * / @ and the comparisons >= <= > < == !=
    lhs: Node
    rhs: Node


@dataclass
class Neg(Node):
    operand: Node


@dataclass
class Index(Node):
    base: Node
    index: Node  # an expression or a SliceSpec


@dataclass
class Subscripts(Node):
    """Several subscripts of one index, ``x[i, j, 0:2]``: one per leading axis."""

    items: list  # expressions or SliceSpecs


@dataclass
class SliceSpec(Node):
    start: Node | None
    stop: Node | None


@dataclass
class Vector(Node):
    items: list


# ---- blocks -------------------------------------------------------------------------


@dataclass
class Setting(Node):
    name: Name
    value: Node


@dataclass
class InputDecl(Node):
    name: Name
    expr: Node
    components: list | None  # of Name


@dataclass
class ReportDecl(Node):
    """``report NAME = EXPR``: an episode metric, evaluated at the episode's end."""

    name: Name
    expr: Node


@dataclass
class TaskBlock(Node):
    name: Name
    inputs: list
    settings: list
    reports: list = field(default_factory=list)  # of ReportDecl


@dataclass
class SkillBlock(Node):
    """``skill NAME { env = …  input x = …  reward = …  policy = mlp(64, 64)  steps = N }``."""

    name: Name
    inputs: list
    settings: list


@dataclass
class Symbol(Node):
    """A bare nonterminal on a production's right side (``BT := Act``)."""

    name: str


@dataclass
class Rule(Node):
    name: Name
    productions: list  # of Call | Symbol


@dataclass
class GrammarBlock(Node):
    rules: list


@dataclass
class SynthBlock(Node):
    settings: list


@dataclass
class Control(Node):
    """``seq { … }`` / ``fallback { … }`` in a tree."""

    kind: Name
    children: list


@dataclass
class TreeBlock(Node):
    name: Name
    root: Node  # Control | Call


@dataclass
class TypeExpr(Node):
    name: Name
    dims: list


@dataclass
class Formal(Node):
    name: Name
    type: TypeExpr | None  # None: untyped (functions only)


@dataclass
class ParamItem(Node):
    name: Name
    type: TypeExpr
    init: RandomInit | ValueInit | None


@dataclass
class RandomInit(Node):
    call: Call


@dataclass
class ValueInit(Node):
    value: Node


@dataclass
class Let(Node):
    name: Name
    expr: Node


@dataclass
class NodeDef(Node):
    kind: str  # "condition" | "action" | "function"
    name: Name
    formals: list
    params: list
    lets: list
    body: Node


@dataclass
class ConstDecl(Node):
    """``const NAME = EXPR``: a named constant, visible in every expression."""

    name: Name
    value: Node


@dataclass
class Import(Node):
    path: String


@dataclass
class Module(Node):
    items: list
