"""AST → checked program: reads the file and its imports, collects node definitions,
and hands the task, grammar, synth and tree blocks to their checkers."""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from importlib.resources import files

from btc.runtime import expr as ir
from btc.runtime.task import ActionSpace, Task
from btc.runtime.train.config import SynthConfig
from btc.runtime.tree import Tree

from . import ast
from ._call_check import CONTROL_NAMES, tree_node
from ._exprs import LIBRARY, Library, check_function_names, constant
from ._grammar_check import Grammar, PCall, PControl, PSymbol, check_grammar, min_heights
from ._nodes import NodeTemplate
from ._parse import parse_bytes
from ._settings import check_synth, setting_spans
from ._skill_check import check_skill
from ._source import CompileError, Source, Span, slice_text
from ._task_check import check_env_override, check_task, unknown_env

# Grammar, PCall, PControl, PSymbol, min_heights, check_env_override and unknown_env are
# re-exported: other modules import them from here.
__all__ = [
    "Grammar", "PCall", "PControl", "PSymbol", "Program", "check_env_override", "load", "load_skills", "load_text",
    "min_heights", "slice_text", "unknown_env",
]  # fmt: skip

STDLIB = "<stdlib>/nodes.bt"
STD_PREFIX = "std/"  # import "std/minigrid.bt": a file of btc's standard library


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
    synth_spans: dict = field(default_factory=dict)  # setting name -> Span of its value in the synth block
    env_span: Span | None = None  # the task's env = gym(...) expression
    library: Library | None = None  # named constants and functions
    library_texts: list = field(default_factory=list)  # their definitions (std imports as import lines), for output
    skills: dict = field(default_factory=dict)  # name -> SkillSpec, in the file's order
    skill_dirs: dict = field(default_factory=dict)  # name -> its weights' directory as written (relative to the file)

    @property
    def warnings(self) -> list:
        """What is legal here but almost surely a mistake (``CompileWarning``s, with the
        file's own settings); ``btc check`` prints them."""
        from ._warnings import program_warnings

        return program_warnings(self)

    def user_node_texts(self, names=None) -> list:
        """What a self-contained output file needs besides the task and the tree: the
        standard-library imports and the user's constants and functions, then the user's
        node definitions (``names``: only those nodes)."""
        nodes = [t.source_text for t in self.templates.values() if not t.from_stdlib and (names is None or t.name in names)]
        return list(self.library_texts) + nodes

    def make_env(self, **kwargs):
        """The task's gymnasium environment, with its keyword arguments (and ``kwargs``)."""
        if self.task is None:
            raise CompileError(None, "no task block: there is no environment to make", path=self.path)
        return self.task.make_env(**kwargs)


# ---- loading ------------------------------------------------------------------------


MAX_FILE_BYTES = 50_000_000  # a .bt file (or one it imports) at most


def read(path: str) -> bytes:
    """A source file's bytes: a regular file of at most :data:`MAX_FILE_BYTES` (a device
    such as /dev/zero never ends)."""
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):  # a directory: open says so
            raise CompileError(None, "cannot read this file: it is not a regular file (a device, a pipe or a socket)", path=path)
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except ValueError:  # a NUL character in the name
        raise CompileError(None, "cannot read this file: its name holds a NUL character", path=path.replace("\0", "\\x00")) from None
    except OSError as e:
        raise CompileError(None, f"cannot read this file: {e.strerror}", path=path) from None
    if len(data) > MAX_FILE_BYTES:
        raise CompileError(None, f"cannot read this file: it is larger than {MAX_FILE_BYTES // 1_000_000} MB", path=path)
    return data


def load(path: str, text: str | bytes | None = None) -> Program:
    """Parse and check a .bt file (or ``text`` given as if it were that file: its bytes,
    or the decoded text)."""
    data = read(path) if text is None else text if isinstance(text, bytes) else text.encode("utf-8")
    module = parse_bytes(path, data)
    return Checker(path, module).program()


def load_text(text: str, path: str = "<string>") -> Program:
    return load(path, text)


def load_skills(path: str, text: str | None = None) -> Program:
    """The file's skill blocks checked (with the node definitions, constants and
    functions they may read), its task, grammar and trees not: what ``btc skills`` needs
    before the skills it trains exist.  The program it returns has no task or grammar."""
    data = read(path) if text is None else text.encode("utf-8")
    module = parse_bytes(path, data)
    return Checker(path, module).program(skills_only=True)


def _stdlib_module() -> ast.Module:
    data = files("btc.stdlib").joinpath("nodes.bt").read_bytes()
    return parse_bytes(STDLIB, data)


class Checker:
    def __init__(self, path: str, module: ast.Module):
        self.path = path
        self.module = module
        self.templates: dict = {}
        self.definitions: dict = {}  # name -> span of its definition
        self.library = Library(nodes=self.templates)
        self.library_texts: list = []
        self.user_functions: list = []  # names of the functions this file and its imports define

    def program(self, skills_only: bool = False) -> Program:
        token = LIBRARY.set(self.library)
        try:
            return self._program(skills_only)
        finally:
            LIBRARY.reset(token)

    def _program(self, skills_only: bool) -> Program:
        self.library.skill_names = {item.name.id for item in self.module.items if isinstance(item, ast.SkillBlock)}
        self._add_nodes(_stdlib_module(), from_stdlib=True)
        self._imports(self.path, self.module, seen={os.path.abspath(self.path)})
        self._add_nodes(self.module, from_stdlib=False)
        skill_dirs = self._skills()
        source = self._source_of(self.module)
        if skills_only:
            skills = dict(self.library.skills)
            return Program(
                self.path, source, None, self.templates, None, SynthConfig(), [], library=self.library, skills=skills, skill_dirs=skill_dirs
            )
        blocks = self._blocks()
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
        self._check_uncalled(task)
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
            synth_spans=setting_spans(synth_block),
            env_span=next((s.value.span for s in task_block.settings if s.name.id == "env"), None) if task_block else None,
            library=self.library,
            library_texts=self.library_texts,
            skills=dict(self.library.skills),
            skill_dirs=skill_dirs,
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
            std = item.path.value.startswith(STD_PREFIX)
            if std:
                data, target = self._std_file(item), "<stdlib>/" + item.path.value[len(STD_PREFIX) :]
                key = target
            else:
                target = os.path.join(os.path.dirname(path), item.path.value)
                key = os.path.abspath(target)
            if key in seen:
                continue
            seen.add(key)
            if not std:
                try:
                    data = read(target)
                except CompileError as e:
                    shown = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in item.path.value)  # a NUL, written out
                    raise CompileError(item.path.span, f"cannot import '{shown}': {e.message.split(': ', 1)[-1]}") from None
            imported = parse_bytes(target, data)
            for other in imported.items:
                if not isinstance(other, (ast.NodeDef, ast.Import, ast.ConstDecl)):
                    raise CompileError(other.span, "an imported file may hold only node definitions, functions, constants and imports")
            if std:
                self.library_texts.append(f'import "{item.path.value}"')
            self._imports(target, imported, seen)
            self._add_nodes(imported, from_stdlib=std)

    @staticmethod
    def _std_file(item: ast.Import) -> bytes:
        name = item.path.value[len(STD_PREFIX) :]
        library = files("btc.stdlib")
        available = sorted(p.name for p in library.iterdir() if p.name.endswith(".bt") and p.name != "nodes.bt")
        if "/" in name or name not in available:
            listed = ", ".join(f'"{STD_PREFIX}{a}"' for a in available)
            raise CompileError(item.path.span, f"the standard library has no file '{name}'; it has {listed}")
        return library.joinpath(name).read_bytes()

    def _add_nodes(self, module: ast.Module, from_stdlib: bool) -> None:
        for item in module.items:
            if isinstance(item, ast.ConstDecl):
                self._define(item.name, "constant")
                value = constant(item.value, f"constant '{item.name.id}'", self.library)
                self.library.consts[item.name.id] = ir.Const(value.shape, value)
                if not from_stdlib:
                    self.library_texts.append(slice_text(item.span.source, item.span))
                continue
            if isinstance(item, ast.NodeDef) and item.kind == "function":
                self._check_function(item)
                self._define(item.name, "function")
                self.library.functions[item.name.id] = item
                if not from_stdlib:
                    self.user_functions.append(item.name.id)
                    self.library_texts.append(slice_text(item.span.source, item.span))
                continue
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

    def _skills(self) -> dict:
        """The file's skill blocks into the library; returns {name: dir as written}."""
        dirs: dict = {}
        for item in self.module.items:
            if not isinstance(item, ast.SkillBlock):
                continue
            if item.name.id in ir.FUNCTIONS or item.name.id in CONTROL_NAMES:
                raise CompileError(item.name.span, f"'{item.name.id}' is a built-in name; give the skill another name")
            self._define(item.name, "skill")
            spec, dirs[item.name.id] = check_skill(item, os.path.dirname(self.path))
            self.library.skills[spec.name] = spec
            self.library_texts.append(slice_text(item.span.source, item.span))
        return dirs

    def _define(self, name: ast.Name, what: str) -> None:
        if name.id in self.definitions:
            prev = self.definitions[name.id]
            where = "the standard library" if prev.source.path.startswith("<stdlib>") else f"{prev.source.path}:{prev.line}"
            raise CompileError(name.span, f"duplicate definition of {what} '{name.id}' (first defined in {where})")
        self.definitions[name.id] = name.span

    def _check_uncalled(self, task: Task | None) -> None:
        """The file's own definitions that no grammar or tree calls: what is wrong with
        them whatever their arguments (an unknown name) is reported now, not at their first use."""
        action = task.action if task is not None else ActionSpace(True, 2)
        for template in self.templates.values():
            if not template.from_stdlib and not template.used:
                template.check_names(action)
        for name in self.user_functions:
            check_function_names(self.library.functions[name], self.library)

    @staticmethod
    def _check_function(item: ast.NodeDef) -> None:
        if item.params:
            raise CompileError(item.params[0].span, f"function '{item.name.id}' cannot have parameters: a function is a named expression")
        seen: set = set()
        for part in [*item.formals, *item.lets]:
            if part.name.id in seen:
                raise CompileError(part.name.span, f"'{part.name.id}' is defined twice in function '{item.name.id}'")
            seen.add(part.name.id)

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
