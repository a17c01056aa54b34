"""Soft semantics: the derivation graph as a differentiable torch policy (paper §3.1–3.2).

Every subtree evaluates, batched over states, to a *soft outcome* ``(SA, S0, FA, F0, out)``:
the probabilities of (success, an action ran), (success, none ran), (failure, an action
ran), (failure, none ran), and the expected first action (zero where none ran).  A
condition with score c gives S0 = σ(c/T), F0 = 1 − σ(c/T); an action with value a gives
SA = 1, out = a.  ``seq`` and ``fallback`` fold their children left to right (the
fold below); a position is the softmax(ω)-weighted mixture of its productions' outcomes; the policy value is ``out + (1 − SA − FA) · default``.  As T → 0
with one-hot ω this is exactly the tick interpreter, which is what makes the search's
greedy tree mean what the graph meant.

The evaluation plan is made once.  Node calls that share a node instance and argument
expressions form a *site group*: their parameters are stacked, so the group's body is
evaluated once for all of them.  Positions are grouped into *waves* by height (a position
comes after all its children) and, within a wave, by the shape of their productions; one
wave group is evaluated for all its members at once on gathered child outcomes.  Python
work per forward pass is therefore proportional to the number of groups, not positions.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import torch
from torch import nn

from ..expr import evaluate
from ..graph import DerivationGraph, GControl, GRef, GSite, Position, Production
from ..tree import CONTROL, Fallback, Leaf, Sequence, control_name
from .torch_ops import torch_ops


class SoftGraph(nn.Module):
    """The derivation graph's soft semantics.

    Parameters: ``omega`` (flat: one logit per production at every position with more
    than one; see :meth:`position_logits`), ``theta.<group>.<param>`` (one tensor per site
    group and parameter, stacked over the group's sites) and ``log_std`` (continuous
    actions).  :meth:`arch_parameters` and :meth:`node_parameters` are the two groups
    that synthesis alternates between.
    """

    # buffers, set by register_buffer in __init__ (declared here for the type checker)
    default: torch.Tensor
    cond_base: torch.Tensor
    cond_slope: torch.Tensor
    act_status: torch.Tensor
    fold_ran: torch.Tensor
    fold_keep_seq: torch.Tensor
    fold_keep_fallback: torch.Tensor
    arch_temperature: torch.Tensor

    def __init__(
        self,
        graph: DerivationGraph,
        task,
        temperature: float = 1.0,
        seed: int = 0,
        dtype=None,
        log_std: float = 0.0,
        default_scale: float = 1.0,
    ):
        super().__init__()
        dtype = dtype or torch.get_default_dtype()
        self.graph, self.task, self.temperature = graph, task, float(temperature)
        # discrete actions: the policy samples from softmax(value / action_temperature)
        self.action_temperature = 1.0
        self.n_act = task.action.n
        rng = np.random.default_rng(seed)
        # default_scale > 0 sharpens the default logits (a discrete tick that runs no action)
        # without moving their argmax, so the hard semantics is unchanged.
        default = task.action.default_value() * (default_scale if task.action.discrete else 1.0)
        self.register_buffer("default", torch.as_tensor(default, dtype=dtype), persistent=False)
        k = N_STATUS + self.n_act
        base, slope, act = torch.zeros(k, dtype=dtype), torch.zeros(k, dtype=dtype), torch.zeros(N_STATUS, dtype=dtype)
        base[F0], slope[S0], slope[F0] = 1.0, 1.0, -1.0  # condition: S0 = p, F0 = 1 - p
        act[SA] = 1.0  # action: SA = 1
        ran = torch.zeros(k, k, dtype=dtype)  # c ↦ (c.SA + c.S0, 0, c.FA + c.F0, 0, 0…): "c ran, then…"
        ran[SA, SA] = ran[S0, SA] = ran[FA, FA] = ran[F0, FA] = 1.0
        buffers = {"cond_base": base, "cond_slope": slope, "act_status": act, "fold_ran": ran}
        for kind, keep in KEEP.items():
            mask = torch.ones(k, dtype=dtype)
            mask[[c for c in range(N_STATUS) if c not in keep]] = 0.0
            buffers[f"fold_keep_{kind}"] = mask
        for name, value in buffers.items():
            self.register_buffer(name, value, persistent=False)

        # ---- site groups: sites with the same node instance and argument expressions
        groups: dict = {}
        for site in graph.sites:
            groups.setdefault((id(site.node), id(site.args)), []).append(site)
        self.site_groups = list(groups.values())
        self.theta = nn.ModuleDict()
        self.site_row: dict = {}  # site index -> (group number, row in the group)
        for g, sites in enumerate(self.site_groups):
            inits = [s.initial_params(rng) for s in sites]
            params = nn.ParameterDict()
            for spec in sites[0].node.params:
                params[spec.name] = nn.Parameter(torch.as_tensor(np.stack([i[spec.name] for i in inits]), dtype=dtype))
            self.theta[f"g{g}"] = params
            for row, s in enumerate(sites):
                self.site_row[s.index] = (g, row)

        # ---- ω: a flat vector, one slice per position with a choice
        self.omega_slice: dict = {}
        offset = 0
        for pos in graph.positions:
            if pos.n_choices > 1:
                self.omega_slice[pos.index] = slice(offset, offset + pos.n_choices)
                offset += pos.n_choices
        self.omega = nn.Parameter(torch.zeros(offset, dtype=dtype))
        # softmax(ω / τ): the search anneals τ so that the policy converges to one tree
        self.register_buffer("arch_temperature", torch.ones((), dtype=dtype))
        self.log_std = nn.Parameter(torch.full((0 if task.action.discrete else self.n_act,), float(log_std), dtype=dtype))
        self._plan()

    # ---- the plan -------------------------------------------------------------------
    def _plan(self) -> None:
        """Rows of the outcome store: site groups first (in group order), then positions
        wave by wave.  A position with a single production that is a bare child or node
        call gets no row of its own: it *is* that operand.  Each wave group knows its
        members' operand rows and ω indices."""
        row = 0
        store_row: dict = {}
        for sites in self.site_groups:
            for s in sites:
                store_row[("site", s.index)] = row
                row += 1
        alias: dict = {}  # position key -> the operand key it stands for
        height: dict = {}
        by_wave: dict = {}
        for pos in reversed(self.graph.positions):  # children before parents
            if not pos.productions:
                raise ValueError(f"position {pos.index} ({pos.nonterminal}) has no production within the depth bound")
            key = ("pos", pos.index)
            keys = [k for p in pos.productions for k in _operands(p.body)]
            if len(pos.productions) == 1 and isinstance(pos.productions[0].body, (GRef, GSite)):
                alias[key] = keys[0]
                height[key] = height.get(keys[0], 0)
                continue
            height[key] = 1 + max(height.get(k, 0) for k in keys)
            sig = tuple(_signature(p.body) for p in pos.productions)
            by_wave.setdefault(height[key], {}).setdefault(sig, []).append(pos)

        def resolve(key):
            while key in alias:
                key = alias[key]
            return store_row[key]

        self.waves = []
        for h in sorted(by_wave):
            wave = []
            for sig, members in by_wave[h].items():
                operands = [[resolve(k) for p in pos.productions for k in _operands(p.body)] for pos in members]
                omega_idx = None
                if len(sig) > 1:
                    omega_idx = torch.tensor(
                        [list(range(self.omega_slice[p.index].start, self.omega_slice[p.index].stop)) for p in members]
                    )
                # operand-major, so that each operand's gathered [G, B, K] block is contiguous
                wave.append((sig, torch.tensor(operands, dtype=torch.long).T.contiguous(), omega_idx))
            for pos in [p for members in by_wave[h].values() for p in members]:
                store_row[("pos", pos.index)] = row
                row += 1
            self.waves.append(wave)
        self.root_row = resolve(("pos", self.graph.root.index))

    # ---- parameters -----------------------------------------------------------------
    def arch_parameters(self) -> list:
        return [self.omega]

    def node_parameters(self) -> list:
        return [p for p in self.theta.parameters()] + ([self.log_std] if self.log_std.numel() else [])

    def position_logits(self, index: int):
        """The production logits at a position (ω / τ), None where it has no choice."""
        return self.omega[self.omega_slice[index]] / self.arch_temperature if index in self.omega_slice else None

    def choice_probs(self) -> dict:
        """{position index: production probabilities} for every position with a choice."""
        with torch.no_grad():
            return {i: torch.softmax(self.omega[s] / self.arch_temperature, -1).cpu().numpy() for i, s in self.omega_slice.items()}

    def arch_entropy(self) -> torch.Tensor:
        """Mean entropy (nats) of the production choice over the positions that have one."""
        ents = [_entropy(self.omega[s] / self.arch_temperature) for s in self.omega_slice.values()]
        return torch.stack(ents).mean() if ents else torch.zeros((), dtype=self.omega.dtype)

    def theta_group(self, g: int) -> nn.ParameterDict:
        """Site group ``g``'s parameters: {parameter name: [sites in the group, ...]}."""
        return cast(nn.ParameterDict, self.theta[f"g{g}"])

    def site_params(self, index: int) -> dict:
        """The trained parameters of one node call, as numpy arrays."""
        g, row = self.site_row[index]
        return {name: p[row].detach().cpu().double().numpy().copy() for name, p in self.theta_group(g).items()}

    # ---- the forward pass -----------------------------------------------------------
    def forward(self, inputs: dict, history: dict | None = None) -> torch.Tensor:
        """``inputs``: {input name: [B, ...]} from ``task.input_values(obs, torch_ops())``;
        ``history``: {(site, slot): [B, ...]}.  Returns the policy value [B, act_n]
        (discrete actions: the logits, divided by ``action_temperature``)."""
        history = history or {}
        batch = _batch_size(inputs)
        chunks = [self._site_outcomes(g, sites, inputs, history, batch) for g, sites in enumerate(self.site_groups)]
        for wave in self.waves:
            store = torch.cat(chunks, 0) if len(chunks) > 1 else chunks[0]
            for sig, operands, omega_idx in wave:
                gathered = store.index_select(0, operands.reshape(-1)).view(*operands.shape, batch, -1)
                ops = iter(gathered.unbind(0))
                outcomes = [self._pattern(s, ops) for s in sig]
                if omega_idx is None:
                    mixed = outcomes[0]
                else:
                    weights = torch.softmax(self.omega[omega_idx] / self.arch_temperature, -1)  # [G, n_prod]
                    stacked = torch.stack(outcomes, 1)  # [G, n_prod, B, K]
                    # einsum("gp,gpbk->gbk") is this bmm, bit for bit, with fewer operations around it
                    mixed = torch.bmm(weights.unsqueeze(1), stacked.view(*stacked.shape[:2], -1)).view(stacked.shape[0], batch, -1)
                chunks.append(mixed)
        store = torch.cat(chunks, 0) if len(chunks) > 1 else chunks[0]
        root = store[self.root_row]
        ran = root[:, SA] + root[:, FA]
        value = root[:, N_STATUS:] + (1.0 - ran)[:, None] * self.default
        if self.action_temperature != 1.0 and self.task.action.discrete:
            value = value / self.action_temperature  # the argmax, hence the hard tree, is unchanged
        return value

    def site_value(self, g: int, inputs: dict, history: dict, params: dict | None = None) -> torch.Tensor:
        """Site group ``g``'s node outputs [S, B] (conditions' scores) or [S, B, act_n]
        (actions' values), possibly broadcast over B; ``params`` replaces the group's
        parameters ({name: [S, 1 or B, ...]})."""
        xp = torch_ops()
        sites = self.site_groups[g]
        node = sites[0].node
        env = {name: evaluate(e, inputs, xp) for name, e in sites[0].args.items()}
        for name, p in self.theta_group(g).items():
            env[name] = p.reshape(p.shape[0], 1, *p.shape[1:])  # [S, 1, ...] broadcasts over B
        env.update(params or {})
        hist = {h.slot: torch.stack([history[s.index, h.slot] for s in sites]) for h in node.histories}
        return evaluate(node.body, env, xp, hist)

    def _site_outcomes(self, g: int, sites: list, inputs: dict, history: dict, batch: int) -> torch.Tensor:
        """Packed outcomes [S, B, K] of one site group, its body evaluated once for all."""
        node = sites[0].node
        value = self.site_value(g, inputs, history)
        n = len(sites)
        if node.kind == "condition":
            p = torch.sigmoid(value.expand(n, batch) / self.temperature)
            return torch.addcmul(self.cond_base, p.unsqueeze(-1), self.cond_slope)
        return torch.cat([self.act_status.expand(n, batch, N_STATUS), value.expand(n, batch, self.n_act)], -1)

    def _pattern(self, sig, operands) -> torch.Tensor:
        """A production body's packed outcome; ``operands`` yields the packed outcomes of
        its sites and child positions in the order :func:`_operands` lists them."""
        if sig == "leaf":
            return next(operands)
        kind, children = sig
        keep = self.fold_keep_seq if kind == "seq" else self.fold_keep_fallback
        acc = self._pattern(children[0], operands)
        for child in children[1:]:
            acc = _fold(kind, self.fold_ran, keep, acc, self._pattern(child, operands))
        return acc

    def distribution(self, value: torch.Tensor):
        """The action distribution for policy values: Categorical over logits, or a
        Gaussian with the learned log-std."""
        if self.task.action.discrete:
            return torch.distributions.Categorical(logits=value, validate_args=False)
        return torch.distributions.Normal(value, self.log_std.exp().expand_as(value), validate_args=False)

    def sample(self, value: torch.Tensor, noise: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """An action per row of ``value`` and its log-probability, as sampling
        :meth:`distribution` and scoring the sample does it (the same random draws and
        arithmetic, bit for bit), without the distribution object that cost more than
        the operations at an acting step's batch of a few environments.  ``noise``
        (continuous only): a standard-normal draw to use instead of a fresh one."""
        if self.task.action.discrete:
            logits = _normalized(value)
            action = torch.multinomial(torch.softmax(logits, -1).reshape(-1, value.shape[-1]), 1, True).T.reshape(value.shape[:-1])
            return action, logits.gather(-1, action.unsqueeze(-1)).squeeze(-1)
        scale = self.log_std.exp().expand_as(value)
        action = torch.normal(value, scale) if noise is None else value + scale * noise
        return action, _gaussian_log_prob(action, value, scale).sum(-1)

    def log_prob_entropy(self, value: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The log-probability of ``action`` [B] and the entropy [B] of :meth:`distribution`
        at policy values ``value`` (summed over action dimensions when continuous), by the
        same tensor operations torch.distributions performs, without building the
        distribution object: PPO's loss needs only these two, every minibatch."""
        if self.task.action.discrete:
            logits = _normalized(value)
            logp = logits.gather(-1, action.long().unsqueeze(-1)).squeeze(-1)
            probs = torch.softmax(logits, dim=-1)
            entropy = -(torch.clamp(logits, min=torch.finfo(logits.dtype).min) * probs).sum(-1)
            return logp, entropy
        scale = self.log_std.exp().expand_as(value)
        return _gaussian_log_prob(action, value, scale).sum(-1), (0.5 + 0.5 * _LOG_2PI + torch.log(scale)).sum(-1)


# ---- the soft-outcome algebra -------------------------------------------------------------
#
# A packed outcome is [..., K]: the status channels SA, S0, FA, F0, then the action value.
# Folding a child c into the accumulator a is, for seq (g, h = S0, SA) and fallback
# (g, h = F0, FA) alike,
#
#     a ⊗ c = a.g · c  +  a.h · ran(c)  +  keep ⊙ a,      ran(c) = (c.SA + c.S0, 0, c.FA + c.F0, 0, 0…)
#
# with keep = (FA, F0, out) for seq and (SA, S0, out) for fallback.  Term by term this is the
# contract's algebra, e.g. seq's FA = a.S0·c.FA + a.SA·(c.FA + c.F0) + a.FA and its
# out = a.S0·c.out + a.out; fallback's SA = a.F0·c.SA + a.FA·(c.SA + c.S0) + a.SA.

_LOG_2PI = math.log(2 * math.pi)
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))  # as torch.distributions.Normal.log_prob computes it

SA, S0, FA, F0 = range(4)
N_STATUS = 4
GATE = {"seq": (S0, SA), "fallback": (F0, FA)}  # (g, h): a.g lets c run; a.h means a ran and c's status decides
KEEP = {"seq": (FA, F0), "fallback": (SA, S0)}  # the accumulator's status channels that c leaves as they are


def _fold(kind: str, ran: torch.Tensor, keep: torch.Tensor, a: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    g, h = GATE[kind]
    return torch.addcmul(torch.addcmul(a * keep, a[..., g : g + 1], c), a[..., h : h + 1], c @ ran)


def _normalized(logits: torch.Tensor) -> torch.Tensor:
    """Log-probabilities from logits, as torch.distributions.Categorical normalises them."""
    return logits - logits.logsumexp(dim=-1, keepdim=True)


def _gaussian_log_prob(action: torch.Tensor, mean: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """Each component's log-density, as torch.distributions.Normal.log_prob computes it."""
    return -((action - mean) ** 2) / (2 * scale**2) - scale.log() - _LOG_SQRT_2PI


def _signature(body):
    if isinstance(body, (GSite, GRef)):
        return "leaf"
    return (body.kind, tuple(_signature(c) for c in body.children))


def _operands(body) -> list:
    if isinstance(body, GSite):
        return [("site", body.index)]
    if isinstance(body, GRef):
        return [("pos", body.position)]
    return [key for c in body.children for key in _operands(c)]


def _entropy(logits: torch.Tensor) -> torch.Tensor:
    logp = torch.log_softmax(logits, -1)
    return -(logp.exp() * logp).sum()


def _batch_size(inputs: dict) -> int:
    for v in inputs.values():
        return int(v.shape[0])
    raise ValueError("the task has no inputs")


# ---- trees as graphs ------------------------------------------------------------------


def graph_from_tree(root) -> DerivationGraph:
    """A tree as a one-path derivation graph: one position with one production whose body
    is the tree; each leaf a site (in tick order, as :class:`~btc.runtime.tick.TreePolicy`
    numbers them) initialised with the leaf's parameters."""
    sites: list = []

    def pattern(node):
        if isinstance(node, CONTROL):
            return GControl(control_name(node), [pattern(c) for c in node.children])
        site = GSite(len(sites), node.node, node.args, dict(node.params))
        sites.append(site)
        return site

    body = pattern(root)
    return DerivationGraph(1, [Position(0, "tree", 1, None, [Production("tree", body)])], sites)


def tree_of(graph: DerivationGraph, model: SoftGraph, choose=None):
    """The discrete tree that picks ``choose(position)`` (default: the most likely
    production) at every position reached from the root, with the trained θ."""

    def pick(pos: Position) -> Production:
        if choose is not None:
            return pos.productions[choose(pos)]
        logits = model.position_logits(pos.index)
        return pos.productions[0 if logits is None else int(torch.argmax(logits))]

    def build(body):
        if isinstance(body, GRef):
            return build(pick(graph.positions[body.position]).body)
        if isinstance(body, GSite):
            return Leaf(body.node, body.args, model.site_params(body.index))
        children = [build(c) for c in body.children]
        return Sequence(children) if body.kind == "seq" else Fallback(children)

    return build(pick(graph.root).body)
