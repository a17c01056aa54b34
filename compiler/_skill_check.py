"""Skill blocks checked against their environment, and skill calls in expressions.

``skill NAME { env = gym(…)  input x = EXPR  reward = EXPR  policy = mlp(64, 64)  steps = N
seed = S  dir = "skills/" }`` becomes a :class:`~btc.runtime.skills.SkillSpec`.  The
environment is made and stepped once: the reward may read the numeric keys of the info
that step returns, as ``info["KEY"]`` or by the bare key.  The weights are looked up only
where an expression calls the skill (:func:`skill_call`), so that a file whose skills are
not trained yet still checks, and ``btc skills`` can train them.
"""

from __future__ import annotations

import os

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.skills import SkillError, SkillSpec, numeric_info

from . import ast
from ._exprs import ExprChecker, Scope, constant, describe, info_value, suggest, unreadable_names
from ._source import CompileError, slice_text
from ._task_check import _env

SETTINGS = ("env", "reward", "policy", "steps", "seed", "dir")
DEFAULT_HIDDEN = (64, 64)
DEFAULT_STEPS = 100_000
MIN_STEPS = 64  # one PPO minibatch of the smallest rollout
DEFAULT_DIR = "skills"  # beside the .bt file
READS = ("obs", "next_obs", "act", "reward")  # what a reward reads besides info


def check_skill(block: ast.SkillBlock, base_dir: str) -> tuple:
    """The block as a :class:`SkillSpec` and its ``dir`` as written (relative to the
    file, unless absolute)."""
    name = block.name.id
    settings: dict = {}
    for s in block.settings:
        if s.name.id in settings:
            raise CompileError(s.name.span, f"skill setting '{s.name.id}' is set twice")
        if s.name.id not in SETTINGS:
            raise CompileError(
                s.name.span,
                f"unknown skill setting '{s.name.id}'" + (suggest(s.name.id, SETTINGS) or "; the settings are " + ", ".join(SETTINGS)),
            )
        settings[s.name.id] = s
    for required, example in (("env", 'env = gym("HalfCheetah-v5")'), ("reward", "reward = x_velocity - 0.1 * sum(act * act)")):
        if required not in settings:
            raise CompileError(block.name.span, f"skill '{name}' has no {required}: add {example}")
    env_node = settings["env"].value
    _, env_id, kwargs, env = _env(env_node)
    try:
        obs_space, act_space = env.observation_space, env.action_space
        info = _first_info(env, env_id, env_node)
    finally:
        env.close()
    from gymnasium import spaces

    if not isinstance(obs_space, spaces.Box):
        raise CompileError(env_node.span, f"{env_id}'s observation space is {obs_space}; a skill needs a Box")
    if not isinstance(act_space, spaces.Box) or len(act_space.shape) != 1:
        raise CompileError(env_node.span, f"{env_id}'s action space is {act_space}; a skill's policy is a Gaussian, so it needs a 1-D Box")
    obs_shape = tuple(int(d) for d in obs_space.shape)
    obs = ir.Ref(obs_shape, "obs", "obs")
    input_name, input_text = "obs", "obs"
    input_expr: ir.Expr = obs
    if len(block.inputs) > 1:
        raise CompileError(block.inputs[1].span, f"skill '{name}' reads one input (its policy's observation); combine them in one vector")
    if block.inputs:
        decl = block.inputs[0]
        if decl.components is not None:
            raise CompileError(decl.components[0].span, "a skill's input takes no component names")
        input_expr = ExprChecker(Scope({"obs": obs}, f"input '{decl.name.id}' of skill '{name}'")).check(decl.expr)
        if len(input_expr.shape) > 1:
            raise CompileError(decl.expr.span, f"a skill's input is a real or a vector; this is {describe(input_expr.shape)}")
        input_name, input_text = decl.name.id, slice_text(decl.expr.span.source, decl.expr.span)
    low, high = np.asarray(act_space.low, dtype=np.float64), np.asarray(act_space.high, dtype=np.float64)
    reward_node = settings["reward"].value
    reward = _reward(reward_node, name, obs_shape, len(low), info)
    shapes = numeric_info(info)
    written = _string(settings.get("dir"), DEFAULT_DIR)
    spec = SkillSpec(
        name=name,
        env_id=env_id,
        env_kwargs=kwargs,
        obs_shape=obs_shape,
        input_name=input_name,
        input_expr=input_expr,
        input_text=input_text,
        low=low,
        high=high,
        reward=reward,
        reward_text=slice_text(reward_node.span.source, reward_node.span),
        info_keys=tuple((k, shapes[k]) for k in sorted(_info_read(reward))),
        hidden=_policy(settings.get("policy")),
        steps=_whole(settings.get("steps"), DEFAULT_STEPS, MIN_STEPS, "steps"),
        seed=_whole(settings.get("seed"), 0, 0, "seed"),
        directory=os.path.join(base_dir, written),
        where=block.name.span,
    )
    return spec, written


def _info_read(reward: ir.Expr) -> set:
    return {n[len("info.") :] for kind, n in ir.refs(reward) if kind == "info"}


def _first_info(env, env_id: str, node) -> dict:
    """The info of one step from a reset (the action: zeros, clipped to the bounds)."""
    try:
        env.reset(seed=0)
        action = env.action_space.sample()
        if hasattr(env.action_space, "low"):
            action = np.clip(np.zeros_like(action), env.action_space.low, env.action_space.high)
        info = env.step(action)[4]
    except Exception as e:  # gymnasium environments raise anything
        raise CompileError(node.span, f"gym('{env_id}') fails in its first reset or step ({type(e).__name__}: {e})") from None
    return info


def _reward(node, name: str, obs_shape: tuple, n_act: int, info: dict) -> ir.Expr:
    read = info_value(info)
    keys = read.fields
    values: dict = {
        "obs": ir.Ref(obs_shape, "obs", "obs"),
        "next_obs": ir.Ref(obs_shape, "next_obs", "obs"),
        "act": ir.Ref((n_act,), "act", "act"),
        "reward": ir.Ref((), "reward", "reward"),
        "info": read,
    }
    for key, ref in keys.items():
        if key.isidentifier() and key not in values:
            values[key] = ref
    expr = ExprChecker(Scope(values, f"the reward of skill '{name}'", elsewhere=unreadable_names(read, values))).check(node)
    if expr.shape != ():
        raise CompileError(node.span, f"a reward is a real; this is {describe(expr.shape)}")
    return expr


def _policy(setting) -> tuple:
    if setting is None:
        return DEFAULT_HIDDEN
    node = setting.value
    if not isinstance(node, ast.Call) or node.func.id != "mlp" or node.keywords:
        raise CompileError(node.span, "policy takes mlp(WIDTH, …): the hidden layers' widths, e.g. mlp(64, 64)")
    widths = []
    for arg in node.args:
        v = constant(arg, "a hidden layer's width")
        if v.shape != () or float(v) != int(v) or not 1 <= float(v) <= 4096:
            raise CompileError(arg.span, "a hidden layer's width is a whole number from 1 to 4096")
        widths.append(int(v))
    return tuple(widths)


def _whole(setting, default: int, least: int, what: str) -> int:
    if setting is None:
        return default
    v = constant(setting.value, f"skill setting '{what}'")
    if v.shape != () or float(v) != int(v) or float(v) < least or float(v) >= 2**63:
        raise CompileError(setting.value.span, f"skill setting '{what}' is a whole number >= {least:,}, below 2^63")
    return int(v)


def _string(setting, default: str) -> str:
    if setting is None:
        return default
    if not isinstance(setting.value, ast.String) or not setting.value.value:
        raise CompileError(setting.value.span, 'dir takes a directory as a string, relative to this file: dir = "skills/"')
    return setting.value.value


def skill_call(checker: ExprChecker, node: ast.Call, spec: SkillSpec, nets: dict) -> ir.Expr:
    """``forward(x)``: the skill's frozen policy on ``x``, which must have the shape the
    skill reads.  Its weights are loaded (once per program, into ``nets``) and checked
    against the declaration; a missing or mismatched file is reported at the call."""
    name = spec.name
    if node.keywords or len(node.args) != 1:
        span = node.keywords[0].span if node.keywords else node.span
        raise CompileError(span, f"skill '{name}' takes one argument, what it observes: {describe(spec.in_shape)}")
    arg = checker.check(node.args[0])
    if arg.shape != spec.in_shape:
        raise CompileError(
            node.args[0].span,
            f"skill '{name}' reads {describe(spec.in_shape)} (its input {spec.input_name}), but this is {describe(arg.shape)}",
        )
    net = nets.get(name)
    if net is None:
        from btc.runtime.train.skill_weights import load_net

        try:
            net = load_net(spec)
        except SkillError as e:
            where = spec.where.source.path if spec.where is not None else "FILE"
            raise CompileError(node.func.span, f"skill '{name}': {e}; train it with `btc skills {where}`") from None
        nets[name] = net
    return ir.Skill((spec.n_act,), name, arg, net)
