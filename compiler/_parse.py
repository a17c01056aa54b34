"""Text → AST.  lark parses with ``grammar/bt.lark``; a transformer builds the dataclasses
of :mod:`.ast`.  Every failure, from bytes that are not text to a missing brace, becomes a
:class:`CompileError` at the place it happened."""

from __future__ import annotations

import ast as pyast
import re
from functools import lru_cache

import lark
from lark import Token, v_args
from lark.visitors import Transformer_NonRecursive

from btc import grammar

from . import ast
from ._source import CompileError, Source, Span, normalize_newlines

MAX_LINE = 10_000  # characters
MAX_NESTING = 64  # open brackets
MAX_DEPTH = 200  # syntax-tree depth


@lru_cache(maxsize=1)
def _parser() -> lark.Lark:
    return lark.Lark(grammar.source(), parser="lalr", propagate_positions=True, maybe_placeholders=True)


@lru_cache(maxsize=1)
def _expr_parser() -> lark.Lark:
    return lark.Lark(grammar.source(), parser="lalr", propagate_positions=True, maybe_placeholders=True, start="expr")


def parse_expr(path: str, text: str) -> ast.Node:
    """One expression on its own (``btc eval --env 'gym("ID", size = 16)'``), its errors
    located in ``text`` as a source named ``path``."""
    source = Source(path, normalize_newlines(text))
    _check_raw(source)
    try:
        tree = _expr_parser().parse(source.text)
    except lark.exceptions.UnexpectedInput as e:
        raise _syntax_error(source, e, "text") from None
    _check_depth(source, tree)
    try:
        return _ToAst(source).transform(tree)
    except lark.exceptions.VisitError as e:
        raise e.orig_exc from None


def parse_bytes(path: str, data: bytes) -> ast.Module:
    return parse_text(path, decode(path, data))


def decode(path: str, data: bytes) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = normalize_newlines(data[: e.start].decode("utf-8", errors="replace"))
        source = Source(path, prefix + "?")
        raise CompileError(
            Span.at(source, len(prefix)),
            f"this file is not UTF-8 text (byte 0x{data[e.start]:02x}); .bt files are UTF-8",
        ) from None
    return text[1:] if text.startswith("\ufeff") else text


def parse_text(path: str, text: str) -> ast.Module:
    text = normalize_newlines(text)  # CR and CRLF line endings count as LF, for lark too
    source = Source(path, text)
    _check_raw(source)
    try:
        tree = _parser().parse(text)
    except lark.exceptions.UnexpectedInput as e:
        raise _syntax_error(source, e) from None
    _check_depth(source, tree)
    try:
        return _ToAst(source).transform(tree)
    except lark.exceptions.VisitError as e:  # lark wraps what the transformer raises
        raise e.orig_exc from None


def _check_raw(source: Source) -> None:
    text = source.text
    nul = text.find("\x00")
    if nul >= 0:
        raise CompileError(Span.at(source, nul), "NUL byte in the source: is this a binary file?")
    offset = 0
    for line in text.split("\n"):
        if len(line) > MAX_LINE:
            raise CompileError(
                Span.at(source, offset + MAX_LINE),
                f"line is {len(line)} characters long; the limit is {MAX_LINE}",
            )
        offset += len(line) + 1
    too_deep, _ = _scan_brackets(text)
    if too_deep is not None:
        raise CompileError(Span.at(source, too_deep), f"brackets nested more than {MAX_NESTING} deep")


def _scan_brackets(text: str):
    """Brackets outside comments and strings: the offset of the first one nested deeper
    than MAX_NESTING (or None), and the offsets of those never closed."""
    stack: list = []
    too_deep = None
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c == '"':
            j = i + 1
            while j < n and text[j] not in '"\n':
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            continue
        if c in "([{":
            stack.append(i)
            if len(stack) > MAX_NESTING and too_deep is None:
                too_deep = i
        elif c in ")]}" and stack:
            stack.pop()
        i += 1
    return too_deep, stack


def _unclosed_bracket(text: str):
    _, stack = _scan_brackets(text)
    return stack[-1] if stack else None


def _check_depth(source: Source, tree: lark.Tree) -> None:
    stack = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        if d > MAX_DEPTH:
            meta = node.meta
            span = Span(source, meta.line, meta.column, meta.line, meta.column + 1)
            raise CompileError(
                span,
                f"expression more than {MAX_DEPTH} operations deep (a chain of {MAX_DEPTH} '+' is that deep too);"
                " split it with 'let', or into constants or functions",
            )
        stack.extend((c, d + 1) for c in node.children if isinstance(c, lark.Tree))


_FRIENDLY = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string",
    "NODE_KIND": "'condition', 'action' or 'function'",
    "$END": "the end of the file",
}


def _describe_terminal(name: str) -> str:
    if name in _FRIENDLY:
        return _FRIENDLY[name]
    for t in _parser().terminals:
        if t.name == name:
            if isinstance(t.pattern, lark.lexer.PatternStr):
                return f"'{t.pattern.value}'"
            return name.lower()
    return name.lower()


OPERATORS = {"'*'", "'+'", "'-'", "'/'", "'@'", "'>='", "'<='", "'>'", "'<'", "'=='", "'!='", "'['"}


def _expected(names) -> str:
    described = {_describe_terminal(n) for n in names}
    if len(described & OPERATORS) > 1:  # after a complete expression: say so, not all seven
        described = (described - OPERATORS - {"'='"}) | {"an operator"}
    ordered = sorted(described, key=lambda d: (d.startswith("a"), d))
    if not ordered:
        return ""
    if len(ordered) == 1:
        return ordered[0]
    return ", ".join(ordered[:-1]) + " or " + ordered[-1]


def _syntax_error(source: Source, e: lark.exceptions.UnexpectedInput, whole: str = "file") -> CompileError:
    """``whole``: what the source is to the user ("file", or "text" for an option's value)."""
    if isinstance(e, lark.exceptions.UnexpectedCharacters):
        offset: int = e.pos_in_stream  # type: ignore[assignment]  # lark types it as None; the lexer sets the position
        char = source.text[offset]
        if char == '"' and '"' not in source.text[offset + 1 :].split("\n", 1)[0]:
            return CompileError(Span.at(source, offset), 'this string is never closed: end it with " on the same line')
        return CompileError(Span.at(source, offset), f"unexpected character {char!r}")
    token: Token | None = getattr(e, "token", None)
    if isinstance(e, lark.exceptions.UnexpectedEOF) or token is None or token.type == "$END":
        unclosed = _unclosed_bracket(source.text)
        if unclosed is not None:
            char = source.text[unclosed]
            return CompileError(Span.at(source, unclosed), f"this '{char}' is never closed: the {whole} ends first")
        offset = len(source.text.rstrip())
        expected = _expected(getattr(e, "expected", ()) or ())
        msg = f"unexpected end of {'file' if whole == 'file' else 'the ' + whole}" + (f": expected {expected}" if expected else "")
        return CompileError(Span.at(source, max(0, offset - 1)), msg)
    expected = _expected(e.expected)  # type: ignore[attr-defined]  # UnexpectedToken has it; lark's base class does not declare it
    what = f"'{token.value}'" if token.type != "NAME" else f"name '{token.value}'"
    assert token.line is not None and token.column is not None  # the lexer's tokens carry positions
    span = Span(source, token.line, token.column, token.line, token.column + len(token.value))
    assert token.start_pos is not None
    before = source.text[: token.start_pos]
    if token.value in COMPARISON_TOKENS and _compared(before):
        return CompileError(
            span, f"unexpected '{token.value}': comparisons do not chain; write each one and multiply them, e.g. (0 < x) * (x < 1)"
        )
    bare = _BARE_NAME.search(before)
    if expected == "'(' or '{'" and bare is not None:
        name = bare.group(1)
        start = bare.start(1)
        what_is = (
            "a tree holds node calls and control nodes, not the grammar's nonterminals"
            if name[:1].isupper()
            else "a node is called with its arguments, name(...), and a control node holds its children, name { ... }"
        )
        return CompileError(Span.at(source, start, len(name)), f"'{name}' needs '(' or '{{': {what_is}")
    return CompileError(span, f"unexpected {what}: expected {expected}")


COMPARISON_TOKENS = ("<", "<=", ">", ">=", "==", "!=")


def _compared(before: str) -> bool:
    """Whether the expression that ends ``before`` holds a comparison outside brackets:
    read back to its start (an unclosed bracket, a comma or a line's start)."""
    depth = 0
    for i in range(len(before) - 1, -1, -1):
        c = before[i]
        if c in ")]}":
            depth += 1
        elif c in "([{":
            if depth == 0:
                return False
            depth -= 1
        elif depth == 0 and (c in ",\n"):
            return False
        elif depth == 0 and c in "<>" or depth == 0 and c == "=" and i > 0 and before[i - 1] in "=!<>":
            return True
    return False


_BARE_NAME = re.compile(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*$")  # the name just before the unexpected token


def _binop(op: str):
    """A transformer method building ``ast.BinOp`` with operator ``op``."""

    @v_args(meta=True)
    def method(self, meta, children):
        lhs, rhs = children
        return ast.BinOp(self._span(meta), op, lhs, rhs)

    return method


RESERVED = frozenset(
    "task skill grammar synth tree condition action function const import input param let return as".split()
)  # docs/language.md


class _ToAst(Transformer_NonRecursive):
    def __init__(self, source: Source):
        super().__init__(visit_tokens=False)
        self.source = source

    def _span(self, meta) -> Span:
        return Span(self.source, meta.line, meta.column, meta.end_line, meta.end_column)

    def _tok(self, token: Token) -> Span:
        line, column, end_line, end_column = token.line, token.column, token.end_line, token.end_column
        assert line is not None and column is not None and end_line is not None and end_column is not None
        return Span(self.source, line, column, end_line, end_column)

    def _name(self, token: Token) -> ast.Name:
        return ast.Name(self._tok(token), str(token))

    def _declared(self, token: Token) -> ast.Name:
        """The name a declaration gives, which may not be a reserved word."""
        if str(token) in RESERVED:
            raise CompileError(self._tok(token), f"'{token}' is a reserved word: choose another name")
        return self._name(token)

    # ---- items
    @v_args(meta=True)
    def start(self, meta, items):
        return ast.Module(None, items)

    @v_args(meta=True)
    def import_decl(self, meta, children):
        (tok,) = children
        return ast.Import(self._span(meta), ast.String(self._tok(tok), self._unquote(tok)))

    @v_args(meta=True)
    def const_decl(self, meta, children):
        name, value = children
        return ast.ConstDecl(self._span(meta), self._declared(name), value)

    def _inputs_and_settings(self, block, meta, children):
        """A task or skill block: its name, then input declarations and settings in any order."""
        name, *stmts = children
        inputs = [s for s in stmts if isinstance(s, ast.InputDecl)]
        settings = [s for s in stmts if isinstance(s, ast.Setting)]
        return block(self._span(meta), self._declared(name), inputs, settings)

    @v_args(meta=True)
    def task_block(self, meta, children):
        block = self._inputs_and_settings(ast.TaskBlock, meta, children)
        block.reports = [s for s in children[1:] if isinstance(s, ast.ReportDecl)]
        return block

    @v_args(meta=True)
    def report_decl(self, meta, children):
        name, expr = children
        return ast.ReportDecl(self._span(meta), self._declared(name), expr)

    @v_args(meta=True)
    def skill_block(self, meta, children):
        return self._inputs_and_settings(ast.SkillBlock, meta, children)

    @v_args(meta=True)
    def input_decl(self, meta, children):
        name, expr, components = children
        return ast.InputDecl(self._span(meta), self._declared(name), expr, components)

    def name_list(self, children):
        return [self._declared(t) for t in children if t is not None]

    @v_args(meta=True)
    def setting(self, meta, children):
        name, value = children
        return ast.Setting(self._span(meta), self._name(name), value)

    @v_args(meta=True)
    def grammar_block(self, meta, rules):
        return ast.GrammarBlock(self._span(meta), rules)

    @v_args(meta=True)
    def rule(self, meta, children):
        name, *productions = children
        return ast.Rule(self._span(meta), self._declared(name), productions)

    @v_args(meta=True)
    def symbol(self, meta, children):
        (tok,) = children
        return ast.Symbol(self._tok(tok), str(tok))

    @v_args(meta=True)
    def synth_block(self, meta, settings):
        return ast.SynthBlock(self._span(meta), settings)

    @v_args(meta=True)
    def tree_block(self, meta, children):
        name, root = children
        return ast.TreeBlock(self._span(meta), self._declared(name), root)

    @v_args(meta=True)
    def control(self, meta, children):
        kind, *nodes = children
        return ast.Control(self._span(meta), self._name(kind), nodes)

    @v_args(meta=True)
    def node_def(self, meta, children):
        kind, name, *rest = children
        formals = [c for c in rest if isinstance(c, ast.Formal)]
        params = [p for c in rest if isinstance(c, list) for p in c]
        lets = [c for c in rest if isinstance(c, ast.Let)]
        body = rest[-1]
        return ast.NodeDef(self._span(meta), str(kind), self._declared(name), formals, params, lets, body)

    @v_args(meta=True)
    def formal(self, meta, children):
        name, type_ = children
        return ast.Formal(self._span(meta), self._declared(name), type_)

    @v_args(meta=True)
    def type(self, meta, children):
        name, *dims = children
        return ast.TypeExpr(self._span(meta), self._name(name), [d for d in dims if d is not None])

    def param_decl(self, items):
        return items

    @v_args(meta=True)
    def param_item(self, meta, children):
        name, type_, init = children
        return ast.ParamItem(self._span(meta), self._declared(name), type_, init)

    @v_args(meta=True)
    def init_random(self, meta, children):
        return ast.RandomInit(self._span(meta), children[0])

    @v_args(meta=True)
    def init_value(self, meta, children):
        return ast.ValueInit(self._span(meta), children[0])

    @v_args(meta=True)
    def let_decl(self, meta, children):
        name, expr = children
        return ast.Let(self._span(meta), self._declared(name), expr)

    def return_stmt(self, children):
        return children[0]

    # ---- expressions
    @v_args(meta=True)
    def call(self, meta, children):
        func, *args = children
        args = [a for a in args if a is not None]
        positional = [a for a in args if not isinstance(a, ast.Keyword)]
        keywords = [a for a in args if isinstance(a, ast.Keyword)]
        if keywords:
            first_kw = args.index(keywords[0])
            late = [a for a in args[first_kw:] if not isinstance(a, ast.Keyword)]
            if late:
                raise CompileError(late[0].span, "positional argument after a keyword argument")
        return ast.Call(self._span(meta), self._name(func), positional, keywords)

    @v_args(meta=True)
    def keyword(self, meta, children):
        name, value = children
        return ast.Keyword(self._span(meta), self._name(name), value)

    add = _binop("+")
    sub = _binop("-")
    mul = _binop("*")
    div = _binop("/")
    matmul = _binop("@")
    ge = _binop(">=")
    le = _binop("<=")
    gt = _binop(">")
    lt = _binop("<")
    eq = _binop("==")
    ne = _binop("!=")

    @v_args(meta=True)
    def neg(self, meta, children):
        return ast.Neg(self._span(meta), children[0])

    @v_args(meta=True)
    def index(self, meta, children):
        base, *subs = children
        if len(subs) == 1:
            return ast.Index(self._span(meta), base, subs[0])
        span = Span(self.source, subs[0].span.line, subs[0].span.col, subs[-1].span.end_line, subs[-1].span.end_col)
        return ast.Index(self._span(meta), base, ast.Subscripts(span, subs))

    @v_args(meta=True)
    def slice(self, meta, children):
        start, stop = children
        return ast.SliceSpec(self._span(meta), start, stop)

    @v_args(meta=True)
    def vector(self, meta, children):
        return ast.Vector(self._span(meta), [c for c in children if c is not None])

    def number(self, children):
        (tok,) = children
        text = str(tok)
        return ast.Number(self._tok(tok), float(text.replace("_", "")), text)

    def string(self, children):
        (tok,) = children
        return ast.String(self._tok(tok), self._unquote(tok))

    def name(self, children):
        (tok,) = children
        return self._name(tok)

    def _unquote(self, tok: Token) -> str:
        try:
            return pyast.literal_eval(str(tok))
        except (ValueError, SyntaxError):
            raise CompileError(self._tok(tok), "invalid escape in string") from None
