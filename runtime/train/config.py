"""Every synthesis setting, once: its type, default, range and one-line doc.

:class:`SynthConfig` is the one place they live.  The ``.bt`` synth block, the command
line (``--set KEY=VALUE``) and the Python API (``btc.synthesize(..., search=20000)``)
are all checked by :func:`check_setting` against it, so each gets the same message for
the same mistake; docs/language.md's settings table is generated from it
(:func:`settings_table`).  Torch-free: checking a file needs no training code.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Literal


class SettingError(ValueError):
    """A setting's name or value is wrong; ``str()`` is the message a user sees."""

    def __init__(self, name: str, message: str):
        super().__init__(message)
        self.name = name
        self.message = message


@dataclass(frozen=True)
class Extract:
    """How the trained graph becomes one tree: ``fallback`` (the paper's Algorithm 1:
    every production within ``threshold`` of the likeliest kept, ordered by ``order`` of
    probability) or ``greedy`` (the likeliest production everywhere)."""

    method: Literal["fallback", "greedy"] = "fallback"
    threshold: float = 0.1
    order: Literal["ascending", "descending"] = "ascending"

    def __post_init__(self) -> None:
        """A wrong field raises :class:`SettingError` named after the field."""
        if isinstance(self.threshold, bool) or not isinstance(self.threshold, numbers.Real):
            raise SettingError("threshold", f"threshold is a number (a probability gap), not {type(self.threshold).__name__}")
        if self.method not in ("fallback", "greedy"):
            raise SettingError("method", "extract takes fallback(threshold = 0.1) or greedy()")
        if not 0 <= self.threshold <= 1:
            raise SettingError("threshold", "threshold is a probability gap, between 0 and 1")
        if self.order not in ("ascending", "descending"):
            raise SettingError("order", "order is ascending or descending (of probability)")

    def __str__(self) -> str:
        if self.method == "greedy":
            return "greedy()"
        return f"fallback(threshold = {self.threshold:g}, order = {self.order})"

    def option_text(self) -> str:
        """The form :meth:`parse` reads."""
        return "greedy" if self.method == "greedy" else f"fallback:{self.threshold:g}:{self.order}"

    @classmethod
    def parse(cls, text: str) -> Extract:
        """The command line's form: ``greedy``, ``fallback`` or ``fallback:0.2[:descending]``."""
        if text == "greedy":
            return cls("greedy")
        kind, _, rest = text.partition(":")
        if kind != "fallback":
            raise SettingError("extract", "expected greedy, fallback or fallback:THRESHOLD[:ascending|descending]")
        threshold, _, order = rest.partition(":")
        try:
            value = float(threshold) if threshold else 0.1
        except ValueError:
            raise SettingError("extract", f"the threshold must be a number, not '{threshold}'") from None
        return cls("fallback", value, order or "ascending")  # type: ignore[arg-type]


def setting(default: Any, doc: str, low: float | None = None, high: float | None = None) -> Any:
    """A field of :class:`SynthConfig`: ``low``/``high`` are inclusive bounds."""
    return field(default=default, metadata={"doc": doc, "low": low, "high": high})


MIN_TEMPERATURE = 1e-6  # below it a gate's score / T overflows float32 for ordinary scores (1e-320 made NaN gradients)


@dataclass(frozen=True)
class SynthConfig:
    """The settings of one synthesis run.  ``SynthConfig(search=20000)`` is checked like a
    synth block; :meth:`replace` returns a checked copy."""

    # budgets and shape
    depth: int = setting(3, "derivation-graph depth bound d (levels of nodes, root = 1)", 1)
    max_positions: int = setting(
        100_000, "bound on the derivation graph's positions at that depth: a depth that passes it is refused before the graph is built", 1
    )
    max_parameters: int = setting(
        10_000_000, "bound on the derivation graph's parameters (ω and θ) at that depth: a depth that passes it is refused likewise", 1
    )
    search: int = setting(100_000, "environment steps of architecture search", 0)
    finetune: int = setting(50_000, "environment steps of fine-tuning the extracted tree", 0)
    polish: int = setting(
        0, "environment steps of polishing: the cross-entropy method on the tree's parameters, scored by the hard tree (0 skips it)", 0
    )
    extract: Extract = setting(Extract(), "fallback(threshold = λ, order = ascending) or greedy()")
    catch_all: int = setting(
        0,
        "the action behind the extracted tree, for the ticks in which it runs none: constant() at the task's default action,"
        " or (1) the root's likeliest production that extraction did not keep and that is one action (the paper's grammar:"
        " its Act), with the search's parameters, where the tree with it scores better on 10 hard episodes (counted in"
        " fine-tuning's budget, or polishing's without fine-tuning)",
        0,
        1,
    )
    distill: int = setting(
        1,
        "1 (continuous actions, after a search that some step informed): the extracted tree's node parameters are also"
        " fitted to act as the search's soft policy, on the states of its last rollouts (8,192 or more) and then on the"
        " states the fitted tree reaches acting itself, labelled by the soft policy (distill_rounds rounds of 2,048 steps"
        " at most, within a fifth of fine-tuning's budget, or polishing's without fine-tuning; they end where its own"
        " states fit as well as those it was fitted on); its actions with the hard tree's routing and every parameter with the gates"
        " annealed, the nearer fit taken; where that changes the tree, both are scored on 10 hard episodes (counted"
        " likewise) and the better kept, a tie keeping the tree as extracted; 0: the search's parameters as they are",
        0,
        1,
    )
    distill_rounds: int = setting(
        4,
        "with distill = 1, the most rounds in which the fitted tree acts (2,048 steps each, within a fifth of the next"
        " stage's budget) and is fitted again on the states it reached, labelled by the search's policy (DAgger); 0: the"
        " search's states only",
        0,
        None,
    )
    select_extraction: int = setting(
        0,
        "1: the extract method (fallback also at λ = 0.2, 0.3, 0.5) and greedy extraction, on the search's best and final"
        " parameters, are each scored on 10 hard episodes (counted in fine-tuning's budget, or polishing's without"
        " fine-tuning) and the best tree kept; 0: the extract method on the best parameters",
        0,
        1,
    )
    extract_final: int = setting(
        0,
        "1: the extract tree of the search's final parameters is scored against that of its best ones (by training"
        " return) on the same hard episodes (10, up to 40 while it is ahead; counted in fine-tuning's budget, or"
        " polishing's without fine-tuning) and kept where it is ahead by two standard errors of the paired"
        " differences; 0: the best parameters' tree (select_extraction and catch_all, where on, choose instead)",
        0,
        1,
    )
    seed: int = setting(0, "random seed: the same file and seed give the same tree", 0)
    eval_episodes: int = setting(1000, "episodes of the final hard-tree evaluation", 1)
    checkpoint_every: int = setting(
        10,
        "PPO updates between checkpoints of the search and of fine-tuning (btc synth -o DIR writes DIR/checkpoint.pt;"
        " --resume goes on from it); 0: only at each stage's end",
        0,
    )
    # search: PPO over ω and θ
    temperature: float = setting(1.0, "gate temperature of the soft semantics during search", MIN_TEMPERATURE)
    search_anneal: float = setting(
        1.0,
        "the search anneals ω's softmax temperature and the gate temperature geometrically to this fraction of their start"
        " (1: none): the policy being trained converges to one hard tree, the one extraction takes",
        MIN_TEMPERATURE,
        1,
    )
    action_anneal: float = setting(
        1.0,
        "discrete actions: the search samples from softmax(logits / τ), τ annealed geometrically from 1 at its start to"
        " this at its end, and fine-tuning trains at that τ, so that the policy being trained ends as one that acts well"
        " on its likeliest action, as the hard tree does, not by its own randomness (1: none)",
        MIN_TEMPERATURE,
        1,
    )
    tabular: int = setting(
        1,
        "1: where every part of the observation is a Discrete (a finite state, as in gymnasium's toy-text tasks) and the"
        " actions are discrete, the search's steps go to Q-learning over the observations, and the derivation graph is"
        " fitted to the table's greedy actions (its gates and ω annealed to hard), which extraction then takes; 0: PPO"
        " over the soft graph, as for every other observation",
        0,
        1,
    )
    envs: int = setting(8, "parallel environments", 1)
    rollout: int = setting(32, "steps per environment per PPO update", 1)
    lr: float = setting(0.01, "learning rate of the node parameters θ", 0)
    log_std_lr: float = setting(
        0.001,
        "learning rate of the Gaussian policy's log-std (continuous actions): a tenth of θ's, so that exploration"
        " narrows over the search rather than within its first updates; fine-tuning steps it at the same fraction of finetune_lr",
        0,
    )
    arch_lr: float = setting(0.01, "learning rate of the architecture weights ω", 0)
    critic_lr: float = setting(0.001, "learning rate of the critic", 0)
    gamma: float = setting(0.98, "discount factor", 0, 1)
    gae_lambda: float = setting(0.8, "GAE λ", 0, 1)
    epochs: int = setting(20, "PPO epochs per update", 1)
    minibatches: int = setting(1, "PPO minibatches per epoch", 1)
    clip: float = setting(0.2, "PPO clip range", 0)
    entropy: float = setting(0.0, "entropy bonus of the action distribution", 0)
    arch_entropy: float = setting(
        0.0, "entropy bonus on the architecture weights' choice of production: keeps ω from collapsing where the reward says nothing yet", 0
    )
    arch_wait: int = setting(
        1,
        "1: ω takes no step until some step terminates an episode or pays a reward unlike the first (before that every advantage is the critic's noise); θ steps as ever",
        0,
        1,
    )
    alternate: int = setting(1, "minibatch steps per phase of the ω / θ alternation (0: step both together)", 0)
    anneal: int = setting(1, "1: learning rates decay linearly to 0 over the run; 0: constant", 0, 1)
    grad_clip: float = setting(0.5, "gradient-norm clip, per parameter group", 0)
    log_std: float = setting(
        0.0,
        "initial log-std of the Gaussian policy (continuous actions): the search starts from it, and so does fine-tuning unless the extracted tree scored better than the search's last training return by two standard errors of its selection episodes, where it starts from the log-std the search learned",
    )
    critic_hidden: int = setting(64, "width of the critic MLP's two hidden layers", 1)
    critic_minibatches: int = setting(
        0,
        "0: the critic steps with each policy minibatch; N: the critic is fitted on its own after the policy's epochs, N minibatches an epoch",
        0,
    )
    noise_correlation: float = setting(
        0.0,
        "AR(1) coefficient ρ of the exploration noise on continuous actions: each push lasts about 1/(1−ρ) steps (0: independent noise)",
        0,
        1,
    )
    noise_color: float = setting(
        0.0,
        "exponent β of the exploration noise's spectrum 1/f^β on continuous actions: 0 white (independent steps), 1 pink,"
        " 2 red; each episode's noise is one sequence, every step N(0, 1); noise_correlation > 0 takes precedence",
        0,
        3,
    )
    precondition: int = setting(
        1,
        "1: each node parameter's Adam step is divided by its measured effect on the node's output (RMS of the output's gradient over the states seen), so a step moves every output by about the learning rate whatever the inputs' scales; 0: equal steps per parameter",
        0,
        1,
    )
    normalize: int = setting(
        1,
        "1: the critic reads observations standardised by running statistics and learns returns of rewards divided by the running std of the discounted return (the tree and the reported returns are unchanged); 0: raw",
        0,
        1,
    )
    action_noise: float = setting(0.0, "std of seeded Gaussian noise added to action nodes' initial parameters at the start of search", 0)
    condition_noise: float = setting(
        0.0, "std of seeded Gaussian noise added to condition nodes' initial parameters at the start of search", 0
    )
    default_scale: float = setting(
        1.0, "magnitude of the default action's logit in the soft model (discrete; the argmax, hence the hard tree, is unchanged)", 0.01
    )
    # fine-tuning
    finetune_lr: float = setting(0.01, "learning rate of the node parameters θ during fine-tuning", 0)
    finetune_temperature: float = setting(1.0, "gate temperature at the start of fine-tuning (annealed towards 0.01)", MIN_TEMPERATURE)
    finetune_entropy: float = setting(0.0, "entropy bonus of the action distribution during fine-tuning", 0)
    finetune_evals: int = setting(
        0,
        "times the hard tree is scored (10 episodes, counted in the budget) over fine-tuning; the best three are scored"
        " again on 10 fresh episodes where that takes at most a fifth of the budget, and the best is kept."
        " 0: at each tenth of the run where the selection episodes stay within a fifth of the steps so far, and at the end",
        0,
    )
    # polishing
    polish_population: int = setting(16, "candidate trees per polishing generation", 2)
    polish_episodes: int = setting(3, "episodes that score each candidate (the same episodes for the whole generation)", 1)
    polish_sigma: float = setting(0.5, "initial spread of polishing, in units of each parameter's effect on its node's output", 0)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_setting(f.name, getattr(self, f.name)))

    def replace(self, **changes: Any) -> SynthConfig:
        """A copy with ``changes``, each checked; an unknown name raises :class:`SettingError`."""
        for name in changes:
            spec(name)
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def overrides(self) -> dict:
        """The settings that differ from the defaults, by name."""
        base = SynthConfig()
        return {k: v for k, v in self.as_dict().items() if getattr(base, k) != v}

    @property
    def total_steps(self) -> int:
        """The training budget: search + fine-tuning + polishing."""
        return self.search + self.finetune + self.polish


@dataclass(frozen=True)
class Spec:
    """One setting as the checks and the docs see it."""

    name: str
    type: type
    default: Any
    doc: str
    low: float | None
    high: float | None

    @property
    def range_text(self) -> str:
        if self.low is not None and self.high is not None:
            return f"{self.low:g} – {self.high:g}"
        if self.low is not None:
            return f"≥ {self.low:g}"
        if self.high is not None:
            return f"≤ {self.high:g}"
        return ""

    @property
    def type_name(self) -> str:
        return {int: "int", float: "float", Extract: "extract"}[self.type]


_TYPES = {"int": int, "float": float, "Extract": Extract}


def specs() -> dict[str, Spec]:
    """Every setting, in SynthConfig's order."""
    out = {}
    for f in dataclasses.fields(SynthConfig):
        m = f.metadata
        out[f.name] = Spec(f.name, _TYPES[str(f.type)], f.default, m["doc"], m["low"], m["high"])
    return out


def spec(name: str) -> Spec:
    table = specs()
    if name not in table:
        close = difflib.get_close_matches(name, table, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else "; the settings are " + ", ".join(table)
        raise SettingError(name, f"unknown synth setting '{name}'{hint}")
    return table[name]


FLOAT32_MAX = 3.4028234663852886e38  # the largest 32-bit float: the parameters' and the training's type


def check_setting(name: str, value: Any) -> Any:
    """``value`` as setting ``name`` takes it (an int for a whole-number setting), or a
    :class:`SettingError` with the message the synth block would get."""
    s = spec(name)
    if s.type is Extract:
        if isinstance(value, str):
            return Extract.parse(value)
        if not isinstance(value, Extract):
            raise SettingError(name, "extract takes fallback(threshold = 0.1) or greedy()")
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # numpy's numbers too
        raise SettingError(name, f"synth setting '{name}' takes a number")
    v: int | float = int(value) if isinstance(value, numbers.Integral) else float(value)  # an int stays exact
    if isinstance(v, float) and not math.isfinite(v):
        raise SettingError(name, f"synth setting '{name}' takes a finite number, not {v}")
    if s.type is int:
        if v != int(v):
            raise SettingError(name, f"synth setting '{name}' takes a whole number")
        v = int(v)
        if abs(v) >= 2**63:
            raise SettingError(name, f"synth setting '{name}' takes a whole number below 2^63 (a 64-bit integer)")
    else:
        if isinstance(v, int) and abs(v) > 2**1023:
            raise SettingError(name, f"synth setting '{name}' takes a finite number; this one overflows a float")
        v = float(v)
        if abs(v) > FLOAT32_MAX:
            raise SettingError(name, f"synth setting '{name}' takes a number within ±3.4e38: training computes in 32-bit floats")
    too_low = s.low is not None and v < s.low
    too_high = s.high is not None and v > s.high
    if too_low or too_high:
        if s.low is not None and s.high is not None:
            bound = f"between {s.low:g} and {s.high:g}"
        else:
            bound = f">= {s.low:g}" if too_low else f"<= {s.high:g}"
        raise SettingError(name, f"synth setting '{name}' must be {bound}")
    return v


def settings_table() -> str:
    """The Markdown table of every setting (docs/language.md carries it; a test compares)."""
    rows = ["| setting | type | default | range | meaning |", "|---|---|---|---|---|"]
    for s in specs().values():
        default = str(s.default) if s.type is Extract else f"{s.default:,}" if s.type is int else f"{s.default:g}"
        rows.append(f"| `{s.name}` | {s.type_name} | `{default}` | {s.range_text} | {s.doc} |")
    return "\n".join(rows) + "\n"
