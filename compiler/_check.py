"""AST → checked program: reads the file and its imports, collects node definitions,
and hands the task, grammar, synth and tree blocks to their checkers."""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib.resources import files

from btc.runtime.task import Task
from btc.runtime.train.config import SynthConfig
from btc.runtime.tree import Tree

from . import ast
from ._call_check import CONTROL_NAMES, tree_node
from ._grammar_check import Grammar, PCall, PControl, PSymbol, check_grammar, min_heights
from ._nodes import NodeTemplate
from ._parse import parse_bytes
from ._settings import check_synth
from ._source import CompileError, Source, Span
from ._task_check import check_env_override, check_task, unknown_env

# Grammar, PCall, PControl, PSymbol, min_heights, check_env_override and unknown_env are
# re-exported: other modules import them from here.
__all__ = [
    "Grammar", "PCall", "PControl", "PSymbol", "Program", "check_env_override", "load", "load_text",
    "min_heights", "slice_text", "unknown_env",
]  # fmt: skip

STDLIB = "<stdlib>/nodes.bt"


@dataclass(eq=False)
class Program:
    path: str
    source: Source
    task: Task | None
    templates: dict
    grammar: Grammar | None
    synth: SynthConfig
    trees: list
    task_text: str = ""
    synth_span: Span | None = None

    def user_node_texts(self, names=None) -> list:
        return [t.source_text for t in self.templates.values() if not t.from_stdlib and (names is None or t.name in names)]

    def make_env(self, **kwargs):
        """The task's gymnasium environment, with its keyword arguments (and ``kwargs``)."""
        if self.task is None:
            raise CompileError(None, f"{self.path} has no task block: there is no environment to make", path=self.path)
        return self.task.make_env(**kwargs)


# ---- loading ------------------------------------------------------------------------


def read(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise CompileError(None, f"cannot read this file: {e.strerror}", path=path) from None


def load(path: str, text: str | None = None) -> Program:
    """Parse and check a .bt file (or ``text`` given as if it were that file)."""
    data = read(path) if text is None else text.encode("utf-8")
    module = parse_bytes(path, data)
    return Checker(path, module).program()


def load_text(text: str, path: str = "<string>") -> Program:
    return load(path, text)


def _stdlib_module() -> ast.Module:
    data = files("btc.stdlib").joinpath("nodes.bt").read_bytes()
    return parse_bytes(STDLIB, data)


def slice_text(source: Source, span: Span) -> str:
    lines = source.text.split("\n")
    if span.line == span.end_line:
        return lines[span.line - 1][span.col - 1 : span.end_col - 1]
    out = [lines[span.line - 1][span.col - 1 :]]
    out += lines[span.line : span.end_line - 1]
    out.append(lines[span.end_line - 1][: span.end_col - 1])
    return "\n".join(l.rstrip("\r") for l in out)


class Checker:
    def __init__(self, path: str, module: ast.Module):
        self.path = path
        self.module = module
        self.templates: dict = {}
        self.definitions: dict = {}  # name -> span of its definition

    def program(self) -> Program:
        self._add_nodes(_stdlib_module(), from_stdlib=True)
        self._imports(self.path, self.module, seen={os.path.abspath(self.path)})
        self._add_nodes(self.module, from_stdlib=False)
        blocks = self._blocks()
        source = self._source_of(self.module)
        task_block = blocks.get(ast.TaskBlock)
        task = check_task(task_block, self.templates) if task_block else None
        synth_block = blocks.get(ast.SynthBlock)
        synth = check_synth(synth_block)
        grammar_block = blocks.get(ast.GrammarBlock)
        grammar = None
        if grammar_block is not None:
            if task is None:
                raise CompileError(grammar_block.span, "a grammar needs a task block: the nodes' inputs come from it")
            grammar = check_grammar(grammar_block, task, synth, synth_block, self.templates)
        trees = self._trees(task)
        return Program(
            path=self.path,
            source=source,
            task=task,
            templates=self.templates,
            grammar=grammar,
            synth=synth,
            trees=trees,
            task_text=slice_text(source, task_block.span) if task_block else "",
            synth_span=synth_block.span if synth_block else None,
        )

    @staticmethod
    def _source_of(module: ast.Module) -> Source:
        for item in module.items:
            return item.span.source
        return Source("", "")

    # ---- imports and node definitions
    def _imports(self, path: str, module: ast.Module, seen: set) -> None:
        for item in module.items:
            if not isinstance(item, ast.Import):
                continue
            target = os.path.join(os.path.dirname(path), item.path.value)
            key = os.path.abspath(target)
            if key in seen:
                continue
            seen.add(key)
            try:
                data = read(target)
            except CompileError as e:
                raise CompileError(item.path.span, f"cannot import '{item.path.value}': {e.message.split(': ', 1)[-1]}") from None
            imported = parse_bytes(target, data)
            for other in imported.items:
                if not isinstance(other, (ast.NodeDef, ast.Import)):
                    raise CompileError(other.span, "an imported file may hold only node definitions and imports")
            self._imports(target, imported, seen)
            self._add_nodes(imported, from_stdlib=False)

    def _add_nodes(self, module: ast.Module, from_stdlib: bool) -> None:
        for item in module.items:
            if not isinstance(item, ast.NodeDef):
                continue
            name = item.name
            if name.id in CONTROL_NAMES:
                raise CompileError(name.span, f"'{name.id}' is a built-in control node; give the node another name")
            if name.id in self.definitions:
                prev = self.definitions[name.id]
                where = "the standard library" if prev.source.path == STDLIB else f"{prev.source.path}:{prev.line}"
                raise CompileError(name.span, f"duplicate definition of node '{name.id}' (first defined in {where})")
            self.definitions[name.id] = name.span
            text = slice_text(item.span.source, item.span)
            self.templates[name.id] = NodeTemplate(item, text, from_stdlib)

    def _blocks(self) -> dict:
        out: dict = {}
        for item in self.module.items:
            kind = type(item)
            if kind in (ast.TaskBlock, ast.GrammarBlock, ast.SynthBlock):
                if kind in out:
                    word = {ast.TaskBlock: "task", ast.GrammarBlock: "grammar", ast.SynthBlock: "synth"}[kind]
                    raise CompileError(item.span, f"duplicate {word} block: a file holds at most one")
                out[kind] = item
        return out

    # ---- trees
    def _trees(self, task: Task | None) -> list:
        trees = []
        names: dict = {}
        for block in self.module.items:
            if isinstance(block, ast.TreeBlock):
                if task is None:
                    raise CompileError(block.span, "a tree needs a task block: its nodes read the task's inputs")
                if block.name.id in names:
                    raise CompileError(block.name.span, f"duplicate definition of tree '{block.name.id}'")
                names[block.name.id] = block
                trees.append(Tree(block.name.id, tree_node(block.root, task, self.templates)))
        return trees
