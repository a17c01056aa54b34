"""The task block bound to its environment: settings, action space, inputs, success rule."""

from __future__ import annotations

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.envs import declared_step_limit
from btc.runtime.task import ActionSpace, Input, ObsField, Report, SuccessRule, Task, info_array, keyed

from . import ast
from ._exprs import (
    LIBRARY,
    DictValue,
    ExprChecker,
    Library,
    Scope,
    component_reads,
    constant,
    describe,
    describe_obs,
    info_value,
    suggest,
    unreadable_names,
)
from ._source import CompileError


def check_task(block: ast.TaskBlock, templates: dict) -> Task:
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
    adapter, env_id, kwargs, env = _env(settings["env"].value)
    try:
        obs_space, act_space = env.observation_space, env.action_space
        step_limit = declared_step_limit(env)
        info = _step_info(env, env_id, settings["env"].value.span) if block.reports else {}
    finally:
        env.close()
    fields = obs_fields(obs_space, env_id, settings["env"].value.span)
    obs_shape = (sum(f.size for f in fields),) if fields else tuple(int(d) for d in obs_space.shape)
    if int(np.prod(obs_shape)) == 0:
        raise CompileError(settings["env"].value.span, f"{env_id}'s observation space {obs_space} holds no number for a tree to read")
    action = _action_space(act_space, env_id, settings)
    unreadable = unreadable_keys(obs_space)
    inputs = _inputs(block, obs_shape, fields, unreadable)
    success = _success(settings.get("success"))
    reports = _reports(block, obs_shape, fields, inputs, info, unreadable)
    fallback = templates["constant"].instantiate((), action)
    return Task(
        block.name.id,
        env_id,
        kwargs,
        obs_shape,
        inputs,
        action,
        success,
        adapter,
        constant=fallback,
        obs_fields=fields,
        reports=reports,
        step_limit=step_limit,
    )


EPISODE_VALUES = ("episode_return", "episode_length")  # what a report reads besides obs, the inputs and info


def _step_info(env, env_id: str, span) -> dict:
    """The info of one step from a reset (the action: zeros, clipped to the bounds, or the
    first discrete action): what a report may read."""
    from gymnasium import spaces

    try:
        env.reset(seed=0)
        space = env.action_space
        action = (
            np.clip(np.zeros(space.shape, dtype=space.dtype), space.low, space.high) if isinstance(space, spaces.Box) else space.sample()
        )
        info = env.step(action)[4]
    except Exception as e:  # gymnasium environments raise anything
        raise CompileError(span, f"gym('{env_id}') fails in its first reset or step ({type(e).__name__}: {e})") from None
    return info


def _reports(block: ast.TaskBlock, obs_shape: tuple, fields: tuple, inputs: list, info: dict, unreadable: dict) -> tuple:
    """``report NAME = EXPR`` lines: reals over the last observation (``obs``, the
    inputs), the last step's info (``info["KEY"]`` or the bare key) and
    ``episode_return``, ``episode_length``."""
    values: dict = {"obs": obs_value(obs_shape, fields, unreadable)}
    values.update({i.name: i.expr for i in inputs})
    values.update({name: ir.Ref((), name, "episode") for name in EPISODE_VALUES})
    values["info"] = info_value(info)
    keys = values["info"].fields
    for key, ref in keys.items():
        if key.isidentifier() and key not in values:
            values[key] = ref
    reports: list = []
    for decl in block.reports:
        name = decl.name.id
        if any(r.name == name for r in reports):
            raise CompileError(decl.name.span, f"report '{name}' is declared twice")
        scope = Scope(
            dict(values), f"report '{name}'", components=component_reads(inputs), elsewhere=unreadable_names(values["info"], values)
        )
        expr = ExprChecker(scope).check(decl.expr)
        if expr.shape != ():
            raise CompileError(decl.expr.span, f"a report is a real; this is {describe(expr.shape)}")
        read = sorted({n[len("info.") :] for kind, n in ir.refs(expr) if kind == "info"})
        reports.append(Report(name, expr, tuple((k, keys[k].shape) for k in read), decl.expr.span))
    return tuple(reports)


def obs_fields(space, env_id: str, span) -> tuple:
    """The parts of an observation that is not a Box: a dictionary's readable keys (Box and
    Discrete ones, in the space's order), a tuple's entries (each a Box or a Discrete), or
    a Discrete observation itself; ``()`` for a Box.  Anything else is refused at ``span``."""
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        return ()
    if isinstance(space, spaces.Discrete):
        return (ObsField(None, (), "discrete"),)
    if isinstance(space, spaces.Tuple):
        entries = []
        for i, sub in enumerate(space.spaces):
            if isinstance(sub, spaces.Box):
                entries.append(ObsField(i, tuple(int(d) for d in sub.shape), np.dtype(sub.dtype).name))
            elif isinstance(sub, spaces.Discrete):
                entries.append(ObsField(i, (), "discrete"))
            else:
                raise CompileError(
                    span, f"{env_id}'s observation space is {space}; btc reads a tuple of Box and Discrete spaces, and entry {i} is {sub}"
                )
        return tuple(entries)
    if not isinstance(space, spaces.Dict):
        raise CompileError(
            span, f"{env_id}'s observation space is {space}; btc needs a Box, a Discrete, or a Tuple or Dict of Box and Discrete spaces"
        )
    fields = []
    for key, sub in space.spaces.items():
        if isinstance(sub, spaces.Box):
            fields.append(ObsField(str(key), tuple(int(d) for d in sub.shape), np.dtype(sub.dtype).name))
        elif isinstance(sub, spaces.Discrete):
            fields.append(ObsField(str(key), (), "discrete"))
    if not fields:
        raise CompileError(span, f"{env_id}'s observation space {space} has no Box or Discrete key for the inputs to read")
    return tuple(fields)


def unreadable_keys(space) -> dict:
    """A dictionary observation's keys that :func:`obs_fields` leaves out (text, such as
    MiniGrid's ``mission``), each with what it holds: an error names it, not "no key"."""
    from gymnasium import spaces

    if not isinstance(space, spaces.Dict):
        return {}
    out = {}
    for key, sub in space.spaces.items():
        if not isinstance(sub, (spaces.Box, spaces.Discrete)):
            text = sub.dtype is not None and np.dtype(sub.dtype).kind in "US"
            out[str(key)] = f"text (a {type(sub).__name__})" if text else f"a {type(sub).__name__} space"
    return out


def obs_value(obs_shape: tuple, fields: tuple, unreadable: dict | None = None):
    """What ``obs`` denotes in an input: the observation (a tuple's or a Discrete's as the
    flat vector of its entries), or for a dictionary observation its keys, each read out of
    the flat vector (``unreadable``: the keys it has that cannot be read, and what they hold)."""
    flat = ir.Ref(obs_shape, "obs", "obs")
    if not keyed(fields):
        return flat
    values: dict = {}
    offset = 0
    for f in fields:
        if f.shape == ():
            values[f.key] = ir.Index((), flat, offset)
        else:
            part = ir.Slice((f.size,), flat, offset, offset + f.size)
            values[f.key] = part if len(f.shape) == 1 else ir.Reshape(f.shape, part)
        offset += f.size
    return DictValue("obs", values, dict(unreadable or {}))


def _env(node):
    if not isinstance(node, ast.Call) or node.func.id != "gym":
        raise CompileError(node.span, 'env takes gym("ID", keyword = value, …)')
    if len(node.args) != 1 or not isinstance(node.args[0], ast.String):
        raise CompileError(node.span, 'gym() takes the environment id as a string: gym("CartPole-v1")')
    env_id = node.args[0].value
    import gymnasium as gym

    problem = unknown_env(env_id)
    if problem:
        raise CompileError(node.args[0].span, problem)
    kwargs = {kw.name.id: _literal(kw.value) for kw in node.keywords}
    try:
        env = gym.make(env_id, **kwargs)
    except Exception as e:  # gymnasium raises many kinds for bad keyword arguments
        span = node.keywords[0].span if node.keywords else node.span
        floats = [kw for kw in node.keywords if isinstance(kwargs[kw.name.id], float)]
        if floats and "int" in str(e).lower():
            span = floats[0].span if len(floats) == 1 else span
            names = ", ".join(f"{kw.name.id} = {kwargs[kw.name.id]!r}" for kw in floats)
            hint = f" ({names} {'is a float' if len(floats) == 1 else 'are floats'}: a whole number is written with whole-number literals, constants of whole values and + - * on them)"
            raise CompileError(span, make_failed(env_id, e) + hint) from None
        raise CompileError(span, make_failed(env_id, e)) from None
    if node.keywords:
        _step_once(env, env_id, node)
    return "gym", env_id, kwargs, env


def _step_once(env, env_id: str, node) -> None:
    """A keyword argument of the wrong type often passes gym.make and fails only in the
    first reset or step (``gym("Pendulum-v1", g = "ten")``): try both, now, so that the
    mistake is reported at the keyword, not as an internal error of training."""
    try:
        env.reset(seed=0)
        env.action_space.seed(0)
        env.step(env.action_space.sample())
    except Exception as e:
        span = node.keywords[0].span if len(node.keywords) == 1 else node.span
        names = ", ".join(kw.name.id for kw in node.keywords)
        raise CompileError(
            span,
            f"gym('{env_id}') with {names} fails in its first reset or step ({type(e).__name__}: {e}): check the keyword's value and type",
        ) from None


PYTHON_LITERALS = {"True": "true", "False": "false", "None": "none"}  # what Python habit writes, and the language's word


def _literal(node):
    if isinstance(node, ast.String):
        return node.value
    if isinstance(node, ast.Name) and node.id in ("true", "false"):
        return node.id == "true"
    if isinstance(node, ast.Name) and node.id == "none":
        return None
    if isinstance(node, ast.Name) and node.id in PYTHON_LITERALS:
        raise CompileError(node.span, f"unknown name '{node.id}' in an environment's keyword argument: write {PYTHON_LITERALS[node.id]}")
    if isinstance(node, ast.Vector) and not _numeric(node):  # e.g. FrozenLake's desc = ["SFFF", "FHFH", …]
        return [_literal(item) for item in node.items]
    value = constant(node, "an environment's keyword argument")
    if _integral(node):  # whole numbers written as such stay ints: gymnasium's environments test for int
        return int(value) if value.shape == () else value.astype(np.int64).tolist()
    return float(value) if value.shape == () else value.tolist()


def _integral(node) -> bool:
    """Is a constant written with whole-number literals and named constants of whole
    values only (no ``.`` or exponent), and ``+ - *`` and lists of them?  ``size = 4 + 4``
    is the int 8, ``size = 2 * N`` an int where ``const N = 50``, ``scale = 8 / 2`` the
    float 4.0."""
    if isinstance(node, ast.Name):
        known = (LIBRARY.get() or Library()).consts.get(node.id)
        return known is not None and bool(np.all(np.mod(np.asarray(known.value), 1) == 0))
    if isinstance(node, ast.Number):
        return "." not in node.text and "e" not in node.text.lower() and float(node.value).is_integer()
    if isinstance(node, ast.Neg):
        return _integral(node.operand)
    if isinstance(node, ast.BinOp):
        return node.op in ("+", "-", "*") and _integral(node.lhs) and _integral(node.rhs)
    if isinstance(node, ast.Vector):
        return bool(node.items) and all(_integral(item) for item in node.items)
    return False


def _numeric(node) -> bool:
    """Does a list hold numbers only (a constant array), not strings or true/false/none?"""
    if isinstance(node, ast.Vector):
        return all(_numeric(item) for item in node.items)
    return not isinstance(node, ast.String) and not (isinstance(node, ast.Name) and node.id in ("true", "false", "none"))


def _action_space(space, env_id: str, settings: dict) -> ActionSpace:
    from gymnasium import spaces

    names: tuple = ()
    subset: tuple = ()
    node = settings["actions"].value if "actions" in settings else None
    if isinstance(node, ast.Call) and node.func.id == "subset":
        names, subset = _subset(node, space, env_id)
    elif node is not None:
        if not isinstance(node, ast.Vector) or not all(isinstance(i, ast.Name) for i in node.items):
            raise CompileError(node.span, "actions takes a list of names, actions = [left, right], or subset(left = 0, right = 1, …)")
        names = tuple(i.id for i in node.items)
        for i, item in enumerate(node.items):
            if item.id in names[:i]:
                raise CompileError(item.span, f"action name '{item.id}' is given twice")
    if isinstance(node, ast.Vector) and not node.items:
        count = (
            f"{int(space.n)} actions" if isinstance(space, spaces.Discrete) else f"action's {int(np.prod(space.shape or (1,)))} components"
        )
        raise CompileError(node.span, f"actions = [] names nothing: give one name for each of {env_id}'s {count}, or leave actions out")
    if isinstance(space, spaces.Discrete):
        n = len(subset) if subset else int(space.n)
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
        if not subset and int(space.start):  # Discrete(n, start = k): the environment's actions are k … k + n - 1
            subset = tuple(range(int(space.start), int(space.start) + n))
        return ActionSpace(True, n, names=names, default=default, env_actions=subset)
    if isinstance(space, spaces.Box) and len(space.shape) == 1:
        n = int(space.shape[0])
        if n == 0:
            raise CompileError(settings["env"].value.span, f"{env_id}'s action space {space} has no component to act on")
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


def _subset(node: ast.Call, space, env_id: str) -> tuple:
    """``actions = subset(left = 0, right = 1, forward = 2)``: the task acts with these of
    a discrete space's actions, named; returns (names, environment actions)."""
    from gymnasium import spaces

    if not isinstance(space, spaces.Discrete):
        raise CompileError(node.func.span, f"subset() picks actions of a discrete action space; {env_id}'s is {space}")
    if node.args:
        raise CompileError(node.args[0].span, "subset() takes named actions: subset(left = 0, right = 1)")
    if not node.keywords:
        raise CompileError(node.span, "subset() needs at least one action: subset(left = 0, right = 1)")
    n = int(space.n)
    names: list = []
    actions: list = []
    for kw in node.keywords:
        if kw.name.id in names:
            raise CompileError(kw.name.span, f"action name '{kw.name.id}' is given twice")
        value = constant(kw.value, f"action '{kw.name.id}'")
        v = float(value) if value.shape == () else float("nan")
        if v != int(v) if v == v else True:
            raise CompileError(kw.value.span, f"action '{kw.name.id}' must be one of {env_id}'s action indices, a whole number")
        start = int(space.start)
        if not start <= v < start + n:
            raise CompileError(
                kw.value.span, f"action index {int(v)} is out of range: {env_id} has {n} actions, {start} to {start + n - 1}"
            )
        if int(v) in actions:
            other = names[actions.index(int(v))]
            raise CompileError(kw.value.span, f"action index {int(v)} is given twice (also '{other}')")
        names.append(kw.name.id)
        actions.append(int(v))
    return tuple(names), tuple(actions)


NOT_IN_INPUTS = {
    name: f"an input reads the observation ('obs') and the inputs declared before it, each tick; {what} is read by {where}"
    for name, what, where in (
        ("info", "the step's info", "a task's report and a skill's reward"),
        ("act", "the action", "a skill's reward"),
        ("reward", "the environment's reward", "a skill's reward"),
        ("next_obs", "the next observation", "a skill's reward"),
        ("episode_return", "the episode's return", "a task's report and its success"),
        ("episode_length", "the episode's length", "a task's report"),
    )
}


def _inputs(block: ast.TaskBlock, obs_shape: tuple, fields: tuple = (), unreadable: dict | None = None) -> list:
    values: dict = {"obs": obs_value(obs_shape, fields, unreadable)}
    inputs = []
    for decl in block.inputs:
        name = decl.name.id
        if name in values:
            raise CompileError(decl.name.span, f"duplicate definition of input '{name}'")
        expr = ExprChecker(Scope(dict(values), f"input '{name}'", elsewhere=NOT_IN_INPUTS)).check(decl.expr)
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
        if fields and isinstance(fields[0].key, str):
            raise CompileError(
                block.name.span,
                f"task '{block.name.id}' has a dictionary observation: declare an input, e.g. input x = obs[\"{fields[0].key}\"]",
            )
        inputs.append(Input("obs", values["obs"]))
    return inputs


def _success(setting):
    if setting is None:
        return None
    node = setting.value
    if isinstance(node, ast.Name) and node.id == "terminated":
        return SuccessRule("terminated")
    if isinstance(node, ast.BinOp) and node.op in (">=", ">") and isinstance(node.lhs, ast.Name) and node.lhs.id == "episode_return":
        return SuccessRule("return", float(constant(node.rhs, "the success threshold")), strict=node.op == ">")
    raise CompileError(node.span, "success takes terminated, episode_return >= NUMBER or episode_return > NUMBER")


def unknown_env(env_id: str) -> str | None:
    """Why ``env_id`` names no gymnasium environment (None: it does).  An id of the form
    ``module:EnvId`` imports the module first, as ``gymnasium.make`` does, so a
    third-party package registers its environments."""
    import importlib

    import gymnasium as gym

    from btc.runtime.envs import register

    module, _, name = env_id.rpartition(":")
    register(name)
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            return f"cannot import module '{module}' for environment '{env_id}': {e}"
    if name in gym.registry:
        return None
    namespace = name.partition("/")[0] if "/" in name else None
    if namespace and not module and not any(k.startswith(namespace + "/") for k in gym.registry):
        package = NAMESPACE_PACKAGES.get(namespace)
        where = f" (its environments come with {package[0]}: pip install {package[1]})" if package else ""
        return (
            f"unknown gymnasium environment '{env_id}': no package imported has registered the namespace '{namespace}'{where}; "
            f'write gym("{package[0] if package else "PACKAGE"}:{name}") so that btc imports the package that registers it'
        )
    return f"unknown gymnasium environment '{env_id}'" + (suggest(name, gym.registry.keys()) or "; see gymnasium.registry for the ids")


NAMESPACE_PACKAGES = {"ALE": ("ale_py", "ale-py")}  # a namespace of gymnasium ids -> (the module that registers it, its pip name)


def make_failed(env_id: str, error: Exception) -> str:
    """The message for a ``gym.make`` that raised: a lookup's bare key (FrozenLake's
    ``map_name = "5x5"`` raises KeyError('5x5')) says what it is; a missing Box2D, btc's
    extra that installs it."""
    from gymnasium.error import DependencyNotInstalled

    if isinstance(error, LookupError):
        return (
            f"gym.make('{env_id}') failed: {type(error).__name__} {error} (a keyword argument's value is one the environment does not know)"
        )
    message = (
        f"gym.make('{env_id}') failed: {error or type(error).__name__ + ' (it gave no message: a keyword argument out of its range?)'}"
    )
    if isinstance(error, DependencyNotInstalled) and "Box2D" in str(error):
        message += "; btc's extra installs it from a wheel, without swig: pip install 'btc[box2d]'"
    return message


def check_env_override(task: Task, env: str) -> Task:
    """``btc eval --env ENV``: ENV is a gymnasium id, or the language's own env expression
    ``gym("ID", key = value, …)`` (its mistakes located in the --env text).  The other
    environment must exist and fit the task's observation and action spaces; returns the
    task running in it."""
    import dataclasses

    from gymnasium import spaces

    from ._parse import parse_expr

    span = None
    if "(" in env:
        node = parse_expr("--env", env)
        _, env_id, kwargs, made = _env(node)
        span = node.span
        made.close()
    else:  # a bare id is gym.make(ID) itself: the task's keyword arguments are its environment's
        env_id, kwargs = env, {}
        problem = unknown_env(env_id)
        if problem:
            raise CompileError(None, problem)
    import gymnasium as gym

    try:
        made = gym.make(env_id, **kwargs)
    except Exception as e:  # gymnasium raises many kinds for bad keyword arguments
        raise CompileError(span, make_failed(env_id, e)) from None
    try:
        obs, act = made.observation_space, made.action_space
        step_limit = declared_step_limit(made)
        read = {k: (r.name, shape) for r in task.reports for k, shape in r.info_keys}
        info = _step_info(made, env_id, span) if read else {}
    finally:
        made.close()
    if task.obs_fields:
        fits_obs = isinstance(obs, (spaces.Dict, spaces.Tuple, spaces.Discrete)) and obs_fields(obs, env_id, span) == task.obs_fields
    else:
        fits_obs = isinstance(obs, spaces.Box) and tuple(obs.shape) == task.obs_shape
    if not fits_obs:
        reads = describe_obs(task)
        raise CompileError(span, f"{env_id}'s observations are {obs}, but task '{task.name}' reads {reads}")
    subset = task.action.env_actions
    fits = (
        isinstance(act, spaces.Discrete)
        and task.action.discrete
        and (all(act.contains(np.int64(a)) for a in subset) if subset else int(act.n) == task.action.n and not int(act.start))
    ) or (isinstance(act, spaces.Box) and not task.action.discrete and tuple(act.shape) == task.action.shape)
    if not fits:
        raise CompileError(span, f"{env_id}'s action space {act} does not fit task '{task.name}'")
    for key, (report, shape) in read.items():
        if key not in info:
            raise CompileError(span, f"{env_id}'s step returns no info['{key}'], which report '{report}' reads")
        value = info_array(info[key])
        if isinstance(value, str):
            raise CompileError(span, f"{env_id}'s info['{key}'] is {value}, which btc cannot read, but report '{report}' reads it")
        if value.shape != tuple(shape):
            raise CompileError(
                span, f"{env_id}'s info['{key}'] is {describe(value.shape)}, but report '{report}' reads {describe(tuple(shape))}"
            )
    return dataclasses.replace(task, env_id=env_id, env_kwargs=kwargs, step_limit=step_limit)
