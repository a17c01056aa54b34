"""AST → checked program: the task bound to its environment, node definitions, the
grammar, the synth settings and the trees, with every user mistake reported."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib.resources import files

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.task import ActionSpace, Input, SuccessRule, Task
from btc.runtime.tree import Fallback, Leaf, Sequence, Tree
from btc.runtime.nodes import NodeInstance, Value
from btc.runtime.train.config import SynthConfig

from . import ast
from ._exprs import ExprChecker, Scope, constant, describe, suggest
from ._nodes import NodeTemplate
from ._parse import parse_bytes
from ._settings import check_synth
from ._source import CompileError, Source, Span

CONTROL_NAMES = ("seq", "fallback")
STDLIB = "<stdlib>/nodes.bt"


# ---- the checked grammar --------------------------------------------------------------


@dataclass(eq=False)
class PControl:
    kind: str  # "seq" | "fallback"
    children: list
    span: Span = field(repr=False)


@dataclass(eq=False)
class PSymbol:
    name: str
    span: Span = field(repr=False)


@dataclass(eq=False)
class PCall:
    node: NodeInstance
    args: dict  # name -> Expr over inputs
    init: dict  # param name -> np.ndarray, values the grammar fixes as initial values
    span: Span = field(repr=False)


@dataclass(eq=False)
class Grammar:
    start: str
    rules: dict  # nonterminal -> [production]
    spans: dict  # nonterminal -> Span of its rule's name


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
        return [
            t.source_text
            for t in self.templates.values()
            if not t.from_stdlib and (names is None or t.name in names)
        ]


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
        task = self._task(task_block) if task_block else None
        synth = check_synth(blocks.get(ast.SynthBlock))
        grammar_block = blocks.get(ast.GrammarBlock)
        grammar = None
        if grammar_block is not None:
            if task is None:
                raise CompileError(grammar_block.span, "a grammar needs a task block: the nodes' inputs come from it")
            grammar = self._grammar(grammar_block, task, synth, blocks.get(ast.SynthBlock))
        trees = []
        names: dict = {}
        for block in self.module.items:
            if isinstance(block, ast.TreeBlock):
                if task is None:
                    raise CompileError(block.span, "a tree needs a task block: its nodes read the task's inputs")
                if block.name.id in names:
                    raise CompileError(block.name.span, f"duplicate definition of tree '{block.name.id}'")
                names[block.name.id] = block
                trees.append(Tree(block.name.id, self._tree_node(block.root, task)))
        synth_block = blocks.get(ast.SynthBlock)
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

    # ---- task
    def _task(self, block: ast.TaskBlock) -> Task:
        settings: dict = {}
        for s in block.settings:
            if s.name.id in settings:
                raise CompileError(s.name.span, f"task setting '{s.name.id}' is set twice")
            settings[s.name.id] = s
        known = ("env", "actions", "default", "success")
        for name, s in settings.items():
            if name not in known:
                raise CompileError(
                    s.name.span, f"unknown task setting '{name}'" + (suggest(name, known) or "; the settings are " + ", ".join(known))
                )
        if "env" not in settings:
            raise CompileError(block.name.span, f"task '{block.name.id}' has no environment: add env = gym(\"CartPole-v1\")")
        adapter, env_id, kwargs, env = self._env(settings["env"].value)
        try:
            obs_space, act_space = env.observation_space, env.action_space
        finally:
            env.close()
        from gymnasium import spaces

        if not isinstance(obs_space, spaces.Box):
            raise CompileError(settings["env"].value.span, f"{env_id}'s observation space is {obs_space}; btc needs a Box")
        obs_shape = tuple(int(d) for d in obs_space.shape)
        action = self._action_space(act_space, env_id, settings)
        inputs = self._inputs(block, obs_shape)
        success = self._success(settings.get("success"))
        constant = self.templates["constant"].instantiate((), action)
        return Task(block.name.id, env_id, kwargs, obs_shape, inputs, action, success, adapter, constant=constant)

    def _env(self, node):
        if not isinstance(node, ast.Call) or node.func.id != "gym":
            raise CompileError(node.span, 'env takes gym("ID", keyword = value, …)')
        if len(node.args) != 1 or not isinstance(node.args[0], ast.String):
            raise CompileError(node.span, 'gym() takes the environment id as a string: gym("CartPole-v1")')
        env_id = node.args[0].value
        import gymnasium as gym

        problem = unknown_env(env_id)
        if problem:
            raise CompileError(node.args[0].span, problem)
        kwargs = {kw.name.id: self._literal(kw.value) for kw in node.keywords}
        try:
            env = gym.make(env_id, **kwargs)
        except Exception as e:  # gymnasium raises many kinds for bad keyword arguments
            span = node.keywords[0].span if node.keywords else node.span
            raise CompileError(span, f"gym.make('{env_id}') failed: {e}") from None
        return "gym", env_id, kwargs, env

    def _literal(self, node):
        if isinstance(node, ast.String):
            return node.value
        if isinstance(node, ast.Name) and node.id in ("true", "false"):
            return node.id == "true"
        value = constant(node, "an environment's keyword argument")
        if value.shape == ():
            v = float(value)
            return int(v) if isinstance(node, ast.Number) and v == int(v) and "." not in node.text and "e" not in node.text.lower() else v
        return value.tolist()

    def _action_space(self, space, env_id: str, settings: dict) -> ActionSpace:
        from gymnasium import spaces

        names: tuple = ()
        if "actions" in settings:
            node = settings["actions"].value
            if not isinstance(node, ast.Vector) or not all(isinstance(i, ast.Name) for i in node.items):
                raise CompileError(node.span, "actions takes a list of names: actions = [left, right]")
            names = tuple(i.id for i in node.items)
            for i, item in enumerate(node.items):
                if item.id in names[:i]:
                    raise CompileError(item.span, f"action name '{item.id}' is given twice")
        if isinstance(space, spaces.Discrete):
            n = int(space.n)
            if names and len(names) != n:
                raise CompileError(settings["actions"].value.span, f"{env_id} has {n} actions, but {len(names)} names are given")
            default = 0
            if "default" in settings:
                node = settings["default"].value
                if isinstance(node, ast.Name):
                    if node.id not in names:
                        raise CompileError(node.span, f"unknown action '{node.id}'" + suggest(node.id, names))
                    default = names.index(node.id)
                else:
                    v = float(constant(node, "default"))
                    if v != int(v) or not 0 <= v < n:
                        raise CompileError(node.span, f"default must name an action or be an index from 0 to {n - 1}")
                    default = int(v)
            return ActionSpace(True, n, names=names, default=default)
        if isinstance(space, spaces.Box) and len(space.shape) == 1:
            n = int(space.shape[0])
            if names and len(names) != n:
                raise CompileError(settings["actions"].value.span, f"{env_id}'s action has {n} components, but {len(names)} names are given")
            if "default" in settings:
                raise CompileError(
                    settings["default"].name.span,
                    "default applies to a discrete action space; a continuous tick that runs no action yields zeros",
                )
            low = np.asarray(space.low, dtype=np.float64)
            high = np.asarray(space.high, dtype=np.float64)
            return ActionSpace(False, n, low=low, high=high, names=names)
        raise CompileError(settings["env"].value.span, f"{env_id}'s action space {space} is not supported (Discrete or a 1-D Box)")

    def _inputs(self, block: ast.TaskBlock, obs_shape: tuple) -> list:
        values = {"obs": ir.Ref(obs_shape, "obs", "obs")}
        inputs = []
        for decl in block.inputs:
            name = decl.name.id
            if name in values:
                raise CompileError(decl.name.span, f"duplicate definition of input '{name}'")
            expr = ExprChecker(Scope(dict(values), f"input '{name}'")).check(decl.expr)
            if len(expr.shape) > 1:
                raise CompileError(decl.expr.span, f"an input is a real or a vector; this is {describe(expr.shape)}")
            components = ()
            if decl.components is not None:
                components = tuple(c.id for c in decl.components)
                width = expr.shape[0] if expr.shape else 1
                if len(components) != width:
                    raise CompileError(
                        decl.span, f"input '{name}' has {width} component{'s' if width != 1 else ''}, but {len(components)} names are given"
                    )
                for i, c in enumerate(decl.components):
                    if c.id in components[:i]:
                        raise CompileError(c.span, f"component name '{c.id}' is given twice")
            values[name] = expr
            inputs.append(Input(name, expr, components))
        if not inputs:
            inputs.append(Input("obs", values["obs"]))
        return inputs

    def _success(self, setting):
        if setting is None:
            return None
        node = setting.value
        if isinstance(node, ast.Name) and node.id == "terminated":
            return SuccessRule("terminated")
        if isinstance(node, ast.BinOp) and node.op == ">=" and isinstance(node.lhs, ast.Name) and node.lhs.id == "episode_return":
            return SuccessRule("return", float(constant(node.rhs, "the success threshold")))
        raise CompileError(node.span, "success takes terminated or episode_return >= NUMBER")

    # ---- node calls (grammar productions and tree leaves)
    def call_site(self, call: ast.Call, task: Task):
        name = call.func.id
        template = self.templates.get(name)
        if template is None:
            raise CompileError(
                call.func.span, f"unknown node '{name}'" + (suggest(name, list(self.templates) + list(CONTROL_NAMES)) or "")
            )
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
                    f"its {what}: {', '.join(names)}"
                    for what, names in (("arguments", formals), ("parameters", template.param_names))
                    if names
                )
                raise CompileError(
                    kw.name.span,
                    f"'{name}' has no argument or parameter '{key}'" + (suggest(key, options) or f"; {listing}"),
                )
        for f in formals:
            if f not in bound:
                raise CompileError(call.span, f"missing argument '{f}' of '{name}'")
        scope_values = {i.name: ir.Ref(i.expr.shape, i.name, "input") for i in task.inputs}
        checker = ExprChecker(Scope(scope_values, f"an argument of '{name}' (arguments read the task's inputs)"))
        args = {f: checker.check(bound[f]) for f in formals}
        shapes = {f: e.shape for f, e in args.items()}
        for formal in template.definition.formals:
            self._check_formal(template, formal, args[formal.name.id], bound[formal.name.id], shapes, task)
        node = template.instantiate(tuple(shapes[f] for f in formals), task.action)
        params = {}
        for key, kw in given_params.items():
            spec = node.param(key)
            value = constant(kw.value, f"parameter '{key}'")
            try:
                params[key] = np.broadcast_to(value, spec.shape).astype(np.float64).copy()
            except ValueError:
                extra = ""
                if spec.shape == task.action.shape and template.definition.params and _is_act(template, key):
                    what = f"{task.env_id} has {task.action.n} action{'s' if task.action.n != 1 else ''}" if task.action.discrete else f"{task.env_id}'s action has {task.action.n} component{'s' if task.action.n != 1 else ''}"
                    extra = f" ({what})"
                raise CompileError(
                    kw.value.span,
                    f"parameter '{key}' of '{name}' is {describe(spec.shape)}{extra}, but the value is {describe(value.shape)}",
                )
        return node, args, params

    def _check_formal(self, template, formal: ast.Formal, value: ir.Expr, src, shapes: dict, task: Task) -> None:
        t = formal.type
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
            expected = describe(want) if want is not None else {"vec": "a vector", "mat": "a matrix", "prims": f"mat[k, {task.action.n}]"}[tname]
            raise CompileError(
                src.span, f"argument '{formal.name.id}' of '{template.name}' is {expected}, but this is {describe(got)}"
            )

    # ---- grammar
    def _grammar(self, block: ast.GrammarBlock, task: Task, synth: SynthConfig, synth_block) -> Grammar:
        if not block.rules:
            raise CompileError(block.span, "empty grammar: write at least one rule, e.g. BT := constant()")
        spans: dict = {}
        for rule in block.rules:
            name = rule.name
            if not name.id[0].isupper():
                raise CompileError(name.span, f"nonterminal names start with a capital letter: '{name.id.capitalize()}'")
            if name.id in spans:
                raise CompileError(name.span, f"duplicate definition of nonterminal '{name.id}'")
            spans[name.id] = name.span
        rules = {}
        for rule in block.rules:
            rules[rule.name.id] = [self._production(p, task, spans, top=True) for p in rule.productions]
        start = block.rules[0].name.id
        grammar = Grammar(start, rules, spans)
        self._check_termination(grammar, synth.depth, synth_block)
        return grammar

    def _production(self, node, task: Task, spans: dict, top: bool):
        if isinstance(node, (ast.Symbol, ast.Name)):
            name = node.name if isinstance(node, ast.Symbol) else node.id
            if name not in spans:
                if name in self.templates:
                    raise CompileError(node.span, f"'{name}' is a node: call it, e.g. '{name}(…)'")
                raise CompileError(node.span, f"unknown nonterminal '{name}'" + suggest(name, spans))
            return PSymbol(name, node.span)
        if isinstance(node, ast.Call):
            if node.func.id in CONTROL_NAMES:
                if node.keywords:
                    raise CompileError(node.keywords[0].span, f"'{node.func.id}' takes no keyword arguments")
                if not node.args:
                    raise CompileError(node.span, f"'{node.func.id}' needs at least one child")
                children = [self._production(c, task, spans, top=False) for c in node.args]
                return PControl(node.func.id, children, node.span)
            n, args, params = self.call_site(node, task)
            return PCall(n, args, params, node.span)
        raise CompileError(node.span, "expected a nonterminal, a node call, or seq(…) / fallback(…)")

    def _check_termination(self, grammar: Grammar, depth: int, synth_block) -> None:
        h = min_heights(grammar)
        for name, height in h.items():
            if height is None:
                raise CompileError(
                    grammar.spans[name], f"'{name}' can never derive a complete tree: every production refers back to it"
                )
        need = h[grammar.start]
        if need > depth:
            raise CompileError(
                grammar.spans[grammar.start],
                f"start symbol '{grammar.start}' cannot derive a complete tree within depth {depth} "
                f"(the smallest tree needs depth {need}); raise depth in the synth block",
            )

    # ---- trees
    def _tree_node(self, node, task: Task):
        if isinstance(node, ast.Control):
            kind = node.kind.id
            if kind not in CONTROL_NAMES:
                raise CompileError(
                    node.kind.span, f"unknown control node '{kind}'" + (suggest(kind, CONTROL_NAMES) or "; use seq or fallback")
                )
            children = [self._tree_node(c, task) for c in node.children]
            return Sequence(children) if kind == "seq" else Fallback(children)
        if isinstance(node, ast.Call):
            if node.func.id in CONTROL_NAMES:
                raise CompileError(node.span, f"in a tree, write {node.func.id} {{ … }} with its children in braces")
            instance, args, params = self.call_site(node, task)
            for spec in instance.params:
                if spec.name not in params:
                    if isinstance(spec.init, Value):
                        params[spec.name] = np.broadcast_to(spec.init.value, spec.shape).astype(np.float64).copy()
                    else:
                        raise CompileError(
                            node.span,
                            f"parameter '{spec.name}' of '{instance.name}' needs a value in a tree "
                            f"(it has no default): add {spec.name} = …",
                        )
            return Leaf(instance, args, params)
        raise CompileError(node.span, "expected a node call or seq { … } / fallback { … }")


def _is_act(template: NodeTemplate, key: str) -> bool:
    return any(p.name.id == key and p.type.name.id == "act" for p in template.definition.params)


def min_heights(grammar: Grammar) -> dict:
    """The least depth at which each nonterminal derives a complete tree (None: never).

    Depth counts levels of nodes: a leaf is 1, a control node is one more than its
    deepest child, and a bare nonterminal (``BT := Act``) adds nothing.
    """
    h: dict = {name: None for name in grammar.rules}

    def height(p):
        if isinstance(p, PCall):
            return 1
        if isinstance(p, PSymbol):
            return h[p.name]
        hs = [height(c) for c in p.children]
        return None if any(x is None for x in hs) else 1 + max(hs)

    changed = True
    while changed:
        changed = False
        for name, prods in grammar.rules.items():
            options = [x for x in (height(p) for p in prods) if x is not None]
            best = min(options) if options else None
            if best is not None and (h[name] is None or best < h[name]):
                h[name] = best
                changed = True
    return h


def unknown_env(env_id: str) -> str | None:
    """Why ``env_id`` names no gymnasium environment (None: it does).  An id of the form
    ``module:EnvId`` imports the module first, as ``gymnasium.make`` does, so a
    third-party package registers its environments."""
    import importlib

    import gymnasium as gym

    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            return f"cannot import module '{module}' for environment '{env_id}': {e}"
    if name in gym.registry:
        return None
    return f"unknown gymnasium environment '{env_id}'" + (suggest(name, gym.registry.keys()) or "; see gymnasium.registry for the ids")


def check_env_override(task: Task, env_id: str) -> None:
    """``btc eval --env ID``: the other environment must exist and fit the task's
    observation and action spaces."""
    import gymnasium as gym
    from gymnasium import spaces

    problem = unknown_env(env_id)
    if problem:
        raise CompileError(None, problem)
    env = task.make_env(env_id)
    try:
        obs, act = env.observation_space, env.action_space
    finally:
        env.close()
    if not isinstance(obs, spaces.Box) or tuple(obs.shape) != task.obs_shape:
        raise CompileError(None, f"{env_id}'s observations are {obs}, but task '{task.name}' reads {describe(task.obs_shape)}")
    fits = (
        isinstance(act, spaces.Discrete) and task.action.discrete and int(act.n) == task.action.n
    ) or (isinstance(act, spaces.Box) and not task.action.discrete and tuple(act.shape) == task.action.shape)
    if not fits:
        raise CompileError(None, f"{env_id}'s action space {act} does not fit task '{task.name}'")
