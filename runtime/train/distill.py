"""Distillation: the extracted tree's parameters fitted to the search's soft policy.

Extraction keeps a structure, and the θ its nodes had inside the soft derivation graph —
where each was trained as one term of a blend (ω weighs the productions of every position,
sigmoid gates weigh their branches).  Alone, the same θ computes something else: on
InvertedDoublePendulum a root that blended 0.91 `linear(x)` with two structured
alternatives scored 9359 as the search's policy (its mean action, deterministic, too),
and its extracted `linear(x)` alone 1252; a least-squares line through the blend's
actions on the states it visited scored 9359 again.  So the tree is fitted, by gradient,
to act as the soft policy acts: on the states the search's last rollouts visited
(:attr:`~.ppo.PPOTrainer.recent`, no new environment steps), its policy value against the
search model's — the squared distance of the actions within the action box (continuous),
or the KL divergence from the search's action distribution (discrete).  The gates anneal
geometrically from the fine-tuning's starting temperature to its last as the fit goes, so
what is fitted last is nearly the hard tree; the parameters with the lowest loss at that
last temperature are kept, the extracted ones among them, so a fit never leaves the tree
further from the soft policy than it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..features import HistoryFeatures
from ..task import Task
from ..tree import Tree
from .optim import adam_step, zero_grad
from .ppo import Rollouts
from .soft import SoftGraph, graph_from_tree, tree_of
from .torch_ops import torch_ops

STEPS = 500  # full-batch Adam steps
LR = 0.01
CHUNK = 4096  # states per forward pass of the teacher


@dataclass
class Distilled:
    tree: Tree
    loss_before: float  # the extracted tree's loss, at the last temperature
    loss_after: float  # the kept parameters' (= loss_before where the fit did not beat them)
    states: int

    def note(self) -> str:
        kept = "" if self.loss_after < self.loss_before else ", kept as extracted"
        return f"distilled to the search's policy on {self.states:,} states: loss {self.loss_before:.3g} → {self.loss_after:.3g}{kept}"


def distill(
    task: Task,
    tree: Tree,
    teacher: SoftGraph,
    rollouts: Rollouts,
    temperature: float,
    final_temperature: float,
    seed: int,
    default_scale: float = 1.0,
) -> Distilled:
    """``tree`` with its node parameters fitted to ``teacher`` on ``rollouts``' states."""
    dtype = torch.get_default_dtype()
    graph = graph_from_tree(tree.root)
    student = SoftGraph(graph, task, temperature, seed=seed, default_scale=default_scale)
    valid = rollouts.valid.reshape(-1) > 0
    obs = torch.as_tensor(rollouts.obs.reshape(-1, *rollouts.obs.shape[2:])[valid], dtype=dtype)
    inputs = task.input_values(obs, torch_ops())
    teacher_hist = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])[valid], dtype=dtype) for k, v in rollouts.hist.items()}
    hist = _replayed_history(task, student, rollouts, valid)
    with torch.no_grad():
        target = torch.cat(
            [
                teacher({k: v[i : i + CHUNK] for k, v in inputs.items()}, {k: v[i : i + CHUNK] for k, v in teacher_hist.items()})
                for i in range(0, len(obs), CHUNK)
            ]
        )
    loss_of = _loss(task, target)
    theta = [p for name, p in student.named_parameters() if name.startswith("theta.")]
    opt = torch.optim.Adam(theta, lr=LR, eps=1e-5, foreach=True)

    def last_loss() -> float:
        student.temperature = final_temperature
        with torch.no_grad():
            return float(loss_of(student(inputs, hist)))

    best = before = last_loss()
    best_state = None
    for step in range(STEPS):
        student.temperature = temperature * (final_temperature / temperature) ** (step / max(STEPS - 1, 1))
        loss = loss_of(student(inputs, hist))
        if not torch.isfinite(loss):
            break
        zero_grad(theta)
        loss.backward()
        adam_step(opt)
    if theta:
        after = last_loss()
        if after < best:
            best, best_state = after, {k: v.detach().clone() for k, v in student.state_dict().items()}
    if best_state is None:
        return Distilled(tree, before, before, len(obs))
    student.load_state_dict(best_state)
    return Distilled(Tree(tree.name, tree_of(graph, student)), before, best, len(obs))


def _loss(task: Task, target: torch.Tensor):
    """The distance of a batch of policy values from ``target``'s, as the hard tree acts:
    discrete, KL(target's distribution ‖ the student's); continuous, the squared distance
    of the actions clipped to the box (a value beyond a bound where the target is at it
    costs nothing), each dimension in units of half its range (1 where unbounded)."""
    if task.action.discrete:
        p = torch.softmax(target, -1)
        log_p = torch.log_softmax(target, -1)
        return lambda value: (p * (log_p - torch.log_softmax(value, -1))).sum(-1).mean()
    low = torch.as_tensor(np.asarray(task.action.low, dtype=float), dtype=target.dtype)
    high = torch.as_tensor(np.asarray(task.action.high, dtype=float), dtype=target.dtype)
    half = torch.where(torch.isfinite(high - low), (high - low) / 2, torch.ones_like(low))
    goal = torch.maximum(torch.minimum(target, high), low)
    at_high, at_low = goal >= high, goal <= low

    def loss(value: torch.Tensor) -> torch.Tensor:
        err = value - goal
        err = torch.where((at_high & (err > 0)) | (at_low & (err < 0)), torch.zeros_like(err), err)
        return ((err / half) ** 2).sum(-1).mean()

    return loss


def _replayed_history(task: Task, student: SoftGraph, rollouts: Rollouts, valid: np.ndarray) -> dict:
    """The student's history features (its own node calls') along the rollouts, replayed
    step by step as acting computes them; they restart at every episode's first step and
    at the first rollout's start."""
    features = HistoryFeatures([(s.node, s.args) for s in student.graph.sites])
    if not len(features):
        return {}
    dtype = torch.get_default_dtype()
    steps = []
    features.reset(np.ones(rollouts.obs.shape[1], dtype=bool))
    for t in range(rollouts.obs.shape[0]):
        features.reset(rollouts.first[t].astype(bool))
        steps.append(features.step(task.input_values(rollouts.obs[t])))
    return {
        k: torch.as_tensor(np.stack([s[k] for s in steps]).reshape(-1, *np.shape(steps[0][k])[1:])[valid], dtype=dtype) for k in steps[0]
    }
