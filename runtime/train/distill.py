"""Distillation: the extracted tree's parameters fitted to the search's soft policy
(continuous actions).

Extraction keeps a structure, and the θ its nodes had inside the soft derivation graph —
where each was trained as one term of a blend (ω weighs the productions of every position,
sigmoid gates weigh their branches).  Alone, the same θ computes something else: on
InvertedDoublePendulum a root that blended 0.91 `linear(x)` with two structured
alternatives scored 9359 as the search's policy (its mean action, deterministic, too),
and its extracted `linear(x)` alone 1252; a least-squares line through the blend's
actions on the states it visited scored 9359 again.  So the tree is fitted to act as the
soft policy acts, by the squared distance of its actions from the search model's within
the action box: first on the states the search's last rollouts visited
(:attr:`~.ppo.PPOTrainer.recent`: no new environment steps), then, in a few rounds paid
for by the next stage's budget, also on the states the fitted tree reaches when it acts
itself, which the teacher labels (DAgger: a tree that imitates well where the teacher
went can still drift where it never did).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..features import HistoryFeatures
from ..task import Task
from ..tick import TreePolicy
from ..tree import Tree
from .optim import adam_step, zero_grad
from .ppo import Rollouts
from .soft import SoftGraph, _batch_size, graph_from_tree, tree_of
from .torch_ops import torch_ops

STEPS = 500  # Adam steps of the fit of every parameter ...
MINIBATCH = 512  # ... on this many states each
LR = (0.05, 0.0005)  # ... at a learning rate annealed geometrically from the first to the second
LBFGS_ITERATIONS = 200  # of the actions' fit
ANNEAL = 0.5  # the gates reach the last temperature half-way, and the second half fits the hard tree
CHUNK = 4096  # states per forward pass of the teacher
ROUND_STEPS = 2048  # each round the tree acts this many environment steps
STUDENT_SEED = 2_000_000  # its episodes: reset(seed = STUDENT_SEED + i), apart from selection's and the final evaluation's


@dataclass
class Distilled:
    tree: Tree
    loss_before: float  # the extracted tree's loss on the search's states, at the last temperature
    loss_after: float  # the kept parameters' (= loss_before where no fit beat them)
    states: int  # the search's states
    fit: str = ""  # which fit was kept last ("" where none was)
    rounds: int = 0  # rounds in which the tree acted and its own states were labelled by the teacher
    env_steps: int = 0  # the steps it took in them
    scores: list = field(default_factory=list)  # the hard tree's selection scores as extracted and distilled, where scored
    kept: bool = False  # did the pipeline keep the distilled tree (it scored better; a tie keeps the extracted one)?

    def note(self) -> str:
        own = f" and {self.env_steps:,} of its own in {self.rounds} round{'s' * (self.rounds != 1)}" if self.rounds else ""
        if not self.fit:
            return f"distillation on {self.states:,} states{own} came no nearer the search's policy (loss {self.loss_before:.3g})"
        line = (
            f"distilled to the search's policy on {self.states:,} states{own} ({self.fit}): "
            f"loss {self.loss_before:.3g} → {self.loss_after:.3g}"
        )
        if len(self.scores) == 2:
            kept = "distilled" if self.kept else "as extracted"
            line += f"; kept {kept} ({self.scores[1].mean:.2f} distilled, {self.scores[0].mean:.2f} as extracted)"
        else:
            line += "; kept as extracted: the budget could not score the distilled tree"
        return line


@dataclass
class _States:
    """States to fit on: the tree's inputs and history features there, and the teacher's
    actions."""

    inputs: dict
    hist: dict
    target: torch.Tensor

    def __len__(self) -> int:
        return len(self.target)

    def __add__(self, other: _States) -> _States:
        def cat(a: dict, b: dict) -> dict:
            return {k: torch.cat([a[k], b[k]]) for k in a}

        return _States(cat(self.inputs, other.inputs), cat(self.hist, other.hist), torch.cat([self.target, other.target]))

    @classmethod
    def of(cls, task: Task, student: SoftGraph, teacher: SoftGraph, rollouts: Rollouts, recorded: bool) -> _States:
        """``rollouts``' valid states; the teacher's history features as acting recorded
        them (``recorded``: the search's own rollouts) or replayed along them."""
        dtype = torch.get_default_dtype()
        valid = rollouts.valid.reshape(-1) > 0
        obs = torch.as_tensor(rollouts.obs.reshape(-1, *rollouts.obs.shape[2:])[valid], dtype=dtype)
        inputs = task.input_values(obs, torch_ops())
        if recorded:
            theirs = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])[valid], dtype=dtype) for k, v in rollouts.hist.items()}
        else:
            theirs = _replayed_history(task, teacher, rollouts, valid)
        with torch.no_grad():
            target = torch.cat(
                [
                    teacher({k: v[i : i + CHUNK] for k, v in inputs.items()}, {k: v[i : i + CHUNK] for k, v in theirs.items()})
                    for i in range(0, len(obs), CHUNK)
                ]
            )
        return cls(inputs, _replayed_history(task, student, rollouts, valid), target)


def distill(
    task: Task,
    tree: Tree,
    teacher: SoftGraph,
    rollouts: Rollouts,
    temperature: float,
    final_temperature: float,
    seed: int,
    default_scale: float = 1.0,
    student_steps: int = 0,
    max_rounds: int = 0,
) -> Distilled:
    """``tree`` (of a task with continuous actions) with its node parameters fitted to
    ``teacher`` on ``rollouts``' states, then on the states the fitted tree itself visits:
    each round (as many as ``student_steps`` pays for, ``max_rounds`` at most) the tree
    acts for :data:`ROUND_STEPS` steps, the teacher labels the states it reached, and the
    tree is fitted again on all states so far (DAgger) — a tree fitted closely on the
    teacher's states may still drift where the teacher never went, and fall (an
    InvertedDoublePendulum tree within 0.003 of its teacher on the search's states fell
    within 13 steps).  The rounds end where the tree's own states fit as well as those it
    was fitted on.  Each fit tries two ways from the current parameters — the actions
    alone, with the routing the hard tree has (gates at ``final_temperature``
    throughout: a convex fit for linear actions), and every parameter, conditions too,
    the gates annealed from ``temperature`` over the first half — and keeps the lowest
    loss at ``final_temperature``, the current parameters among the candidates."""
    graph = graph_from_tree(tree.root)
    student = SoftGraph(graph, task, final_temperature, seed=seed, default_scale=default_scale)
    data = _States.of(task, student, teacher, rollouts, recorded=True)
    searched = data
    before = _last_loss(student, data, final_temperature)
    if before == 0.0:  # nothing to gain
        return Distilled(tree, before, before, len(data))
    fit = _fit(student, data, temperature, final_temperature, seed)
    rounds = steps = episodes = 0
    while rounds < max_rounds and steps + ROUND_STEPS <= student_steps:
        visited, n = _acting(task, Tree(tree.name, tree_of(graph, student)), ROUND_STEPS, STUDENT_SEED + episodes)
        rounds, steps, episodes = rounds + 1, steps + ROUND_STEPS, episodes + n
        own = _States.of(task, student, teacher, visited, recorded=False)
        drifted = _last_loss(student, own, final_temperature) > _last_loss(student, data, final_temperature)
        data = data + own
        if not drifted:
            break
        fit = _fit(student, data, temperature, final_temperature, seed) or fit
    after = _last_loss(student, searched, final_temperature)
    if not fit:
        return Distilled(tree, before, before, len(searched), rounds=rounds, env_steps=steps)
    return Distilled(Tree(tree.name, tree_of(graph, student)), before, after, len(searched), fit, rounds, steps)


def _last_loss(student: SoftGraph, data: _States, final_temperature: float) -> float:
    student.temperature = final_temperature
    with torch.no_grad():
        return float(_loss(student.task, data.target)(student(data.inputs, data.hist)))


def _fit(student: SoftGraph, data: _States, temperature: float, final_temperature: float, seed: int) -> str:
    """Both fits from the student's parameters on ``data``; the student is left with the
    lowest loss at ``final_temperature`` (its own parameters where neither beat them).
    Returns the fit kept, "" for none."""
    loss_of = _loss(student.task, data.target)
    start = {k: v.detach().clone() for k, v in student.state_dict().items()}
    best, nearest = _last_loss(student, data, final_temperature), ("", start)
    fits = (("its actions", ("action",), _lbfgs_fit), ("every parameter", ("action", "condition"), _adam_fit))
    for name, kinds, fit in fits:
        student.load_state_dict(start)
        theta = [p for g, sites in enumerate(student.site_groups) if sites[0].node.kind in kinds for p in student.theta_group(g).values()]
        if not theta:
            continue
        fit(student, theta, loss_of, data.inputs, data.hist, temperature, final_temperature, seed)
        after = _last_loss(student, data, final_temperature)
        if after < best:
            best, nearest = after, (name, {k: v.detach().clone() for k, v in student.state_dict().items()})
    student.load_state_dict(nearest[1])
    return nearest[0]


def _acting(task: Task, tree: Tree, steps: int, seed: int) -> tuple[Rollouts, int]:
    """The states ``tree`` visits in ``steps`` environment steps, episode i from
    ``reset(seed = seed + i)`` (the last one cut where the steps end), as one env's
    rollouts; and how many episodes began."""
    policy = TreePolicy(task, tree.root)
    env = task.make_env()
    obs_seen: list[np.ndarray] = []
    first: list[bool] = []
    episodes = 0
    try:
        while len(obs_seen) < steps:
            obs, _ = env.reset(seed=seed + episodes)
            policy.reset()
            episodes += 1
            first.append(True)
            while True:
                obs_seen.append(np.asarray(obs, dtype=np.float64))
                obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                if terminated or truncated or len(obs_seen) == steps:
                    break
                first.append(False)
    finally:
        env.close()
    n = len(obs_seen)
    return Rollouts(np.stack(obs_seen)[:, None], np.array(first[:n])[:, None], np.ones((n, 1)), {}), episodes


def _adam_fit(
    student: SoftGraph, theta: list, loss_of, inputs: dict, hist: dict, temperature: float, final_temperature: float, seed: int
) -> None:
    """:data:`STEPS` Adam steps on minibatches of :data:`MINIBATCH` states (seeded), the
    gates annealed from ``temperature`` to ``final_temperature`` over the first
    :data:`ANNEAL` of them, the learning rate geometrically over all."""
    opt = torch.optim.Adam(theta, lr=LR[0], eps=1e-5, foreach=True)
    size = _batch_size(inputs)
    gen = torch.Generator().manual_seed(seed)
    for step in range(STEPS):
        frac = step / max(STEPS - 1, 1)
        student.temperature = temperature * (final_temperature / temperature) ** min(frac / ANNEAL, 1.0)
        opt.param_groups[0]["lr"] = LR[0] * (LR[1] / LR[0]) ** frac
        b = torch.randint(size, (min(MINIBATCH, size),), generator=gen)
        loss = loss_of(student({k: v[b] for k, v in inputs.items()}, {k: v[b] for k, v in hist.items()}), b)
        if not torch.isfinite(loss):
            return
        zero_grad(theta)
        loss.backward()
        adam_step(opt)


def _lbfgs_fit(student: SoftGraph, theta: list, loss_of, inputs: dict, hist: dict, *_) -> None:
    """L-BFGS with a strong-Wolfe line search, the gates as they are (the last
    temperature's: the temperatures and the seed are the Adam fit's): the actions' fit
    with the routing fixed is smooth (convex for linear actions), and a quasi-Newton step
    copes with inputs of very different scales (an integral beside an angle) where a
    first-order one crawls."""
    opt = torch.optim.LBFGS(theta, lr=1.0, max_iter=LBFGS_ITERATIONS, history_size=20, line_search_fn="strong_wolfe")

    def closure():
        zero_grad(theta)
        loss = loss_of(student(inputs, hist))
        if torch.isfinite(loss):
            loss.backward()
        return loss

    opt.step(closure)


def _loss(task: Task, target: torch.Tensor):
    """The squared distance of a batch of actions from ``target``'s as the environment
    gets them, clipped to the box (a value beyond a bound where the target is at it costs
    nothing), each dimension in units of half its range (1 where unbounded)."""
    low = torch.as_tensor(np.asarray(task.action.low, dtype=float), dtype=target.dtype)
    high = torch.as_tensor(np.asarray(task.action.high, dtype=float), dtype=target.dtype)
    half = torch.where(torch.isfinite(high - low), (high - low) / 2, torch.ones_like(low))
    goal = torch.maximum(torch.minimum(target, high), low)
    at_high, at_low = goal >= high, goal <= low

    def loss(value: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        """``value``: the actions of every state, or of ``rows`` only."""
        g, hi, lo = (goal, at_high, at_low) if rows is None else (goal[rows], at_high[rows], at_low[rows])
        err = value - g
        err = torch.where((hi & (err > 0)) | (lo & (err < 0)), torch.zeros_like(err), err)
        return ((err / half) ** 2).sum(-1).mean()

    return loss


def _replayed_history(task: Task, model: SoftGraph, rollouts: Rollouts, valid: np.ndarray) -> dict:
    """``model``'s history features (its own node calls') along the rollouts, replayed
    step by step as acting computes them; they restart at every episode's first step and
    at the first rollout's start."""
    features = HistoryFeatures([(s.node, s.args) for s in model.graph.sites])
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
