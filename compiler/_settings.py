"""The ``synth`` block's settings: every one with its type, default and meaning.  The CLI
overrides some of them (``--seed``, ``--steps``, ``--depth``, ``--extract``)."""

from __future__ import annotations

from dataclasses import dataclass

from . import ast
from ._exprs import constant, suggest
from ._source import CompileError


@dataclass(frozen=True)
class Setting:
    kind: type  # int | float | "extract"
    default: object
    doc: str
    low: float | None = None
    high: float | None = None


SYNTH_SETTINGS = {
    "depth": Setting(int, 3, "derivation-graph depth bound d (levels of nodes, root = 1)", 1),
    "search": Setting(int, 100_000, "environment steps of architecture search", 0),
    "finetune": Setting(int, 50_000, "environment steps of fine-tuning the extracted tree", 0),
    "extract": Setting("extract", ("fallback", 0.1, "ascending"), "fallback(threshold = λ, order = ascending) or greedy()"),
    "seed": Setting(int, 0, "random seed: the same file and seed give the same tree", 0),
    "temperature": Setting(float, 1.0, "gate temperature of the soft semantics during search", 0),
    "envs": Setting(int, 8, "parallel environments", 1),
    "rollout": Setting(int, 32, "steps per environment per PPO update", 1),
    "lr": Setting(float, 0.01, "learning rate of the node parameters θ", 0),
    "arch_lr": Setting(float, 0.01, "learning rate of the architecture weights ω", 0),
    "critic_lr": Setting(float, 0.001, "learning rate of the critic", 0),
    "gamma": Setting(float, 0.98, "discount factor", 0),
    "gae_lambda": Setting(float, 0.8, "GAE λ", 0),
    "epochs": Setting(int, 20, "PPO epochs per update", 1),
    "minibatches": Setting(int, 1, "PPO minibatches per epoch", 1),
    "clip": Setting(float, 0.2, "PPO clip range", 0),
    "entropy": Setting(float, 0.0, "entropy bonus of the action distribution", 0),
    "arch_entropy": Setting(float, 0.0, "entropy bonus on the architecture weights' choice of production: keeps ω from collapsing where the reward says nothing yet", 0),
    "alternate": Setting(int, 1, "minibatch steps per phase of the ω / θ alternation (0: step both together)", 0),
    "anneal": Setting(int, 1, "1: learning rates decay linearly to 0 over the run; 0: constant", 0),
    "grad_clip": Setting(float, 0.5, "gradient-norm clip, per parameter group", 0),
    "log_std": Setting(float, 0.0, "initial log-std of the Gaussian policy (continuous actions)"),
    "critic_hidden": Setting(int, 64, "width of the critic MLP's two hidden layers", 1),
    "critic_minibatches": Setting(int, 0, "0: the critic steps with each policy minibatch; N: the critic is fitted on its own after the policy's epochs, N minibatches an epoch", 0),
    "noise_correlation": Setting(float, 0.0, "AR(1) coefficient ρ of the exploration noise on continuous actions: each push lasts about 1/(1−ρ) steps (0: independent noise)", 0, 1),
    "action_noise": Setting(float, 0.0, "std of seeded Gaussian noise added to action nodes' initial parameters at the start of search", 0),
    "condition_noise": Setting(float, 0.0, "std of seeded Gaussian noise added to condition nodes' initial parameters at the start of search", 0),
    "default_scale": Setting(float, 1.0, "magnitude of the default action's logit in the soft model (discrete; the argmax, hence the hard tree, is unchanged)", 0.01),
    "finetune_lr": Setting(float, 0.01, "learning rate of the node parameters θ during fine-tuning", 0),
    "finetune_temperature": Setting(float, 1.0, "gate temperature at the start of fine-tuning (annealed towards 0.01)", 0),
    "finetune_entropy": Setting(float, 0.0, "entropy bonus of the action distribution during fine-tuning", 0),
    "finetune_evals": Setting(int, 4, "times the hard tree is scored (10 episodes, counted in the budget) over fine-tuning; the best one is kept", 1),
    "polish": Setting(int, 0, "environment steps of polishing: the cross-entropy method on the tree's parameters, scored by the hard tree (0 skips it)", 0),
    "polish_population": Setting(int, 16, "candidate trees per polishing generation", 2),
    "polish_episodes": Setting(int, 3, "episodes that score each candidate (the same episodes for the whole generation)", 1),
    "polish_sigma": Setting(float, 0.5, "initial spread of polishing, in units of each parameter's effect on its node's output", 0),
    "eval_episodes": Setting(int, 1000, "episodes of the final hard-tree evaluation", 1),
}


def defaults() -> dict:
    return {name: s.default for name, s in SYNTH_SETTINGS.items()}


def check_synth(block: ast.SynthBlock | None) -> dict:
    out = defaults()
    if block is None:
        return out
    seen: dict = {}
    for item in block.settings:
        name = item.name.id
        spec = SYNTH_SETTINGS.get(name)
        if spec is None:
            raise CompileError(
                item.name.span,
                f"unknown synth setting '{name}'" + (suggest(name, SYNTH_SETTINGS) or "; the settings are " + ", ".join(SYNTH_SETTINGS)),
            )
        if name in seen:
            raise CompileError(item.name.span, f"synth setting '{name}' is set twice")
        seen[name] = item
        out[name] = _value(name, spec, item.value)
    return out


def _value(name: str, spec: Setting, node):
    if spec.kind == "extract":
        return check_extract(node)
    value = constant(node, f"synth setting '{name}'")
    if value.shape != ():
        raise CompileError(node.span, f"synth setting '{name}' takes a number")
    v = float(value)
    if spec.kind is int:
        if v != int(v):
            raise CompileError(node.span, f"synth setting '{name}' takes a whole number")
        v = int(v)
    too_low = spec.low is not None and v < spec.low
    too_high = spec.high is not None and v > spec.high
    if too_low or too_high:
        if spec.low is not None and spec.high is not None:
            bound = f"between {spec.low:g} and {spec.high:g}"
        else:
            bound = f">= {spec.low:g}" if too_low else f"<= {spec.high:g}"
        raise CompileError(node.span, f"synth setting '{name}' must be {bound}")
    return v


def check_extract(node) -> tuple:
    if not isinstance(node, ast.Call) or node.func.id not in ("fallback", "greedy"):
        raise CompileError(node.span, "extract takes fallback(threshold = 0.1) or greedy()")
    if node.args:
        raise CompileError(node.args[0].span, f"{node.func.id}() takes keyword arguments only")
    if node.func.id == "greedy":
        if node.keywords:
            raise CompileError(node.keywords[0].span, "greedy() takes no arguments")
        return ("greedy",)
    threshold, order = 0.1, "ascending"
    for kw in node.keywords:
        if kw.name.id == "threshold":
            threshold = float(constant(kw.value, "threshold"))
            if not 0 <= threshold <= 1:
                raise CompileError(kw.value.span, "threshold is a probability gap, between 0 and 1")
        elif kw.name.id == "order":
            if not isinstance(kw.value, ast.Name) or kw.value.id not in ("ascending", "descending"):
                raise CompileError(kw.value.span, "order is ascending or descending (of probability)")
            order = kw.value.id
        else:
            raise CompileError(kw.name.span, f"fallback() has no option '{kw.name.id}'; it has threshold and order")
    return ("fallback", threshold, order)


def parse_extract_option(text: str) -> tuple:
    """``--extract`` on the command line: ``greedy``, ``fallback`` or ``fallback:0.2``."""
    if text == "greedy":
        return ("greedy",)
    kind, _, rest = text.partition(":")
    if kind != "fallback":
        raise ValueError("expected greedy, fallback or fallback:THRESHOLD[:ORDER]")
    threshold, _, order = rest.partition(":")
    return ("fallback", float(threshold) if threshold else 0.1, order or "ascending")
