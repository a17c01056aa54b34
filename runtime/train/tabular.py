"""The tabular search: Q-learning over a finite observation space, then the derivation
graph fitted to its greedy policy.

Where the observation is a Discrete or a tuple of Discretes (gymnasium's toy-text tasks:
FrozenLake, CliffWalking, Taxi, Blackjack) it is the environment's whole state, and the
best policy is a table from observations to actions that Q-learning finds in a few
thousand episodes.  PPO through the soft graph does not: on CliffWalking every search
learned to keep off the cliff and never reached the goal (−1000 at the step limit, where
the table's greedy policy walks the shortest path, −13), and on the slippery FrozenLake
its trees reached the goal in 9% of episodes, the table in about 74%.  So the search's
steps go to Q-learning, and the graph — ω and θ both, the grammar the user wrote — is
fitted by gradient to the table's greedy actions on the observations the table saw
(weighted by how often its last, least random half visited them), its gates and ω's
softmax annealed towards hard so that extraction takes the tree the fit reached.  The
rest of the pipeline is unchanged: the hard tree is what is scored, fine-tuned and
polished.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from ..task import Task
from .optim import adam_step, zero_grad
from .ppo import Update
from .soft import SoftGraph
from .torch_ops import torch_ops

ALPHA = 0.1  # Q-learning's step size
EPSILON = (1.0, 0.05)  # exploration, annealed linearly from the first to the second ...
EXPLORE = 0.5  # ... over this fraction of the steps, then held
REPORT_EVERY = 2048  # steps between progress rows
FIT_STEPS = (400, 800, 300)  # Adam steps of the fit: soft, annealing to hard, hard
STEPS_PER_FIT = FIT_STEPS[0] + 2 * FIT_STEPS[1] + FIT_STEPS[2]  # the annealing runs again once ω is committed
FIT_LR = 0.05
HARD = 0.01  # the gate temperature and ω's softmax temperature the fit ends at
MAX_STATES = 4096  # the most-visited observations the graph is fitted on


def applies(task: Task) -> bool:
    """A finite observation (every part of it a Discrete) and discrete actions."""
    return bool(task.obs_fields) and all(f.dtype == "discrete" for f in task.obs_fields) and task.action.discrete


@dataclass
class Table:
    """Q-values of every observation seen (its flat vector's bytes → [n actions]), the
    visits of each in the last, least random part of learning, and the observations."""

    q: dict = field(default_factory=dict)
    visits: dict = field(default_factory=dict)
    obs: dict = field(default_factory=dict)
    returns: list = field(default_factory=list)  # every finished episode's return, in order
    steps: int = 0

    def values(self, key: bytes, n: int) -> np.ndarray:
        if key not in self.q:
            self.q[key] = np.zeros(n)
        return self.q[key]


def q_learning(task: Task, steps: int, gamma: float, seed: int, report: Callable[[Update], None] | None = None) -> Table:
    """ε-greedy Q-learning for ``steps`` environment steps (one environment; the first
    episode from ``reset(seed=seed)``, ties broken at random, all seeded); a time limit
    bootstraps, a termination does not.  ``report(update)`` every :data:`REPORT_EVERY`
    steps.  Ctrl-C ends it with the table so far."""
    n = task.action.n
    rng = np.random.default_rng(seed)
    env = task.make_env()
    table = Table()
    start = time.time()
    reported = 0
    try:
        flat = _flat(env.reset(seed=seed)[0])
        ret = 0.0
        while table.steps < steps:
            key = flat.tobytes()
            table.obs.setdefault(key, flat)  # the observations acted in: the fit's states
            q = table.values(key, n)
            frac = min(table.steps / max(EXPLORE * steps, 1), 1.0)
            eps = EPSILON[0] + (EPSILON[1] - EPSILON[0]) * frac
            action = int(rng.integers(n)) if rng.random() < eps else int(rng.choice(np.flatnonzero(q == q.max())))
            if frac >= 1.0:
                table.visits[key] = table.visits.get(key, 0) + 1
            obs, reward, terminated, truncated, _ = env.step(action)
            table.steps += 1
            ret += float(reward)
            flat = _flat(obs)
            target = float(reward) + (0.0 if terminated else gamma * table.values(flat.tobytes(), n).max())
            q[action] += ALPHA * (target - q[action])
            if terminated or truncated:
                table.returns.append(ret)
                ret = 0.0
                flat = _flat(env.reset()[0])
            if report is not None and table.steps - reported >= REPORT_EVERY:
                reported = table.steps
                report(progress_row(table, reported // REPORT_EVERY, time.time() - start))
    except KeyboardInterrupt:
        raise Stopped(table) from None
    finally:
        env.close()
    return table


def _flat(obs) -> np.ndarray:
    return np.asarray(obs, dtype=np.float64)


class Stopped(Exception):
    """Ctrl-C during Q-learning, with the table so far."""

    def __init__(self, table: Table):
        super().__init__("stopped")
        self.table = table


def progress_row(table: Table, number: int, seconds: float) -> Update:
    """Q-learning's report, in a PPO update's shape: the mean return of the last 100 episodes."""
    recent = table.returns[-100:]
    return Update(
        update=number,
        step=table.steps,
        mean_return=float(np.mean(recent)) if recent else float("nan"),
        episodes=len(table.returns),
        arch_entropy=float("nan"),
        policy_loss=0.0,
        value_loss=0.0,
        entropy=0.0,
        approx_kl=0.0,
        seconds=seconds,
    )


@dataclass
class Fit:
    states: int  # observations fitted on
    agreement: float  # the share of their visits where the fitted graph's hard action is the table's
    attempts: int = 1  # fits from fresh initial parameters until one agreed everywhere (RESTARTS at most)
    interrupted: bool = False  # Ctrl-C ended the fitting: the best model so far (the one being fitted, if none ended)


RESTARTS = 4  # fits from fresh parameters where the hard graph disagrees with the table somewhere


FIT_REPORT_EVERY = 100  # Adam steps between the fit's progress rows


def share_text(x: float) -> str:
    """A share as a percentage that reads 100.0% only where it is whole: 99.97% is 99.9%."""
    return f"{math.floor(x * 1000) / 10:.1f}%"


def fit_graph(
    make_model: Callable[[int], SoftGraph], task: Task, table: Table, seed: int, report: Callable[[dict], None] | None = None
) -> tuple[SoftGraph, Fit]:
    """A model from ``make_model(seed)`` fitted to the table's greedy actions (:func:`fit`);
    where its hard actions disagree with the table on some observation, again from fresh
    parameters (``make_model(seed + k)``), :data:`RESTARTS` times at most; the best
    agreement is kept, the first on a tie.  ``report(row)`` every :data:`FIT_REPORT_EVERY`
    Adam steps, ``row`` = {"step": steps taken, "of": the most the fits may take, "fit":
    which fit, "agreement": the best so far (None before the first ends), "seconds"}."""
    keys = sorted(table.obs, key=lambda k: -table.visits.get(k, 0))[:MAX_STATES]
    keys.sort()  # a fixed order: the same table gives the same fit
    if not keys:  # no step (search = 0): nothing to fit
        return make_model(seed), Fit(0, 0.0, 0)
    dtype = torch.get_default_dtype()
    obs = torch.as_tensor(np.stack([table.obs[k] for k in keys]), dtype=dtype)
    n = task.action.n
    target = torch.as_tensor([int(np.argmax(table.values(k, n))) for k in keys])
    weight = torch.as_tensor([table.visits.get(k, 0) + 1.0 for k in keys], dtype=dtype)
    weight = weight / weight.sum()
    inputs = task.input_values(obs, torch_ops())
    best: tuple[SoftGraph, Fit] | None = None
    per_fit = STEPS_PER_FIT
    start = time.time()
    for attempt in range(RESTARTS + 1):
        model = make_model(seed + attempt)

        def tick(i: int, attempt: int = attempt) -> None:
            if report is not None and i % FIT_REPORT_EVERY == 0:
                done = attempt * per_fit + i
                so_far = None if best is None else best[1].agreement
                report(
                    {"step": done, "of": per_fit * (RESTARTS + 1), "fit": attempt + 1, "agreement": so_far, "seconds": time.time() - start}
                )

        try:
            agreement = fit(model, inputs, target, weight, seed + attempt, tick)
        except KeyboardInterrupt:
            if best is None:
                best = (model, Fit(len(keys), _agreement(model, inputs, target, weight)))
            best[1].interrupted = True
            break
        if best is None or agreement > best[1].agreement:
            best = (model, Fit(len(keys), agreement))
        if agreement >= 1.0:
            break
    assert best is not None
    best[1].attempts = attempt + 1
    return best


def fit(
    model: SoftGraph, inputs: dict, target: torch.Tensor, weight: torch.Tensor, seed: int, tick: Callable[[int], None] | None = None
) -> float:
    """ω and θ fitted by weighted cross-entropy (Adam, full batch): θ alone first, with ω
    uniform, so that every production's nodes learn what they could do before ω chooses
    (with ω stepping from the start, CliffWalking's fit chose one action for the else
    branch before its condition had learned where to go down, on every seed); then both,
    the gate temperature and ω's softmax temperature annealed geometrically from 1 to
    :data:`HARD`.  Then ω is committed to its likeliest production at every position
    (:func:`commit`) and θ fitted again under that one tree, the gates annealed from 1 to
    :data:`HARD` once more, and held there: annealing does not make ω choose where a blend
    of two productions fits better than either (FrozenLake's root ended at 0.57 / 0.43: the
    blend's argmax agreed with the table on 79% of the visits, the tree extraction took
    from it acted 0 everywhere).  The model is left committed, at that temperature: its hard
    actions are the tree's.  Returns the share of the visits where they are the table's.
    ``tick(i)`` before Adam step ``i`` (counted over both phases)."""
    theta, omega = model.node_parameters(), model.arch_parameters()
    torch.manual_seed(seed)
    opt_theta = torch.optim.Adam(theta, lr=FIT_LR, eps=1e-5, foreach=True)
    opt_omega = torch.optim.Adam(omega, lr=FIT_LR, eps=1e-5, foreach=True)
    soft, anneal, hard = FIT_STEPS

    def step(temperature: float, arch: bool) -> bool:
        model.temperature = temperature
        model.arch_temperature.fill_(temperature)
        logits = model(inputs, {})
        loss = (weight * torch.nn.functional.cross_entropy(logits, target, reduction="none")).sum()
        if not torch.isfinite(loss):
            return False
        zero_grad(theta + omega)
        loss.backward()
        adam_step(opt_theta)
        if arch:
            adam_step(opt_omega)
        return True

    for i in range(soft + anneal):
        if tick is not None:
            tick(i)
        if not step(HARD ** min(max(i - soft, 0) / anneal, 1.0), i >= soft):
            break
    commit(model)
    for i in range(anneal + hard):
        if tick is not None:
            tick(soft + anneal + i)
        if not step(HARD ** min(i / anneal, 1.0), False):
            break
    model.temperature = HARD
    model.arch_temperature.fill_(HARD)
    return _agreement(model, inputs, target, weight)


COMMITTED = 1e3  # the logit margin (at ω's temperature 1) of a committed production: softmax gives it all


def commit(model: SoftGraph) -> None:
    """ω one-hot at every position: its likeliest production (the first on a tie, as
    greedy extraction takes it) gets all of the softmax, at any temperature up to 1."""
    with torch.no_grad():
        for s in model.omega_slice.values():
            logits = model.omega[s]
            best = int(torch.argmax(logits))
            logits.fill_(-COMMITTED)
            logits[best] = 0.0


def _agreement(model: SoftGraph, inputs: dict, target: torch.Tensor, weight: torch.Tensor) -> float:
    """The share of the visits where the model's action, its gates hard (a condition's
    score ≥ 0, as the tree ticks it), is the table's."""
    temperature = model.temperature
    model.temperature = TICK
    try:
        with torch.no_grad():
            agree = (model(inputs, {}).argmax(-1) == target).numpy()
    finally:
        model.temperature = temperature
    w = weight.double().numpy()
    return float(w[agree].sum() / w.sum())  # exactly 1.0 where every observation agrees (a float32 sum fell short)


TICK = 1e-12  # a gate temperature at which sigmoid(score / T) is the tick's step function
