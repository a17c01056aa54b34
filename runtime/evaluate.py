"""Scoring a policy: many episodes, mean ± std of the return, mean length, success rate,
and the task's ``report`` metrics (each a real per episode, from its end)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .task import RunError


@dataclass
class Score:
    mean: float
    std: float
    episodes: int
    mean_length: float
    success_rate: float | None
    returns: list
    lengths: list = field(default_factory=list)
    cut_steps: int = 0  # steps of an episode that a step limit cut short (not counted)
    env_id: str | None = None
    seed: int | None = None  # episode i started from reset(seed = seed + i)
    # the task's reports: name -> one value per counted episode, in the task's order
    metrics: dict = field(default_factory=dict)
    # per episode, the steps played out without the simulator (runtime/cycles.py); empty: none
    skipped: list = field(default_factory=list)

    def metric(self, name: str) -> tuple:
        """A report's mean and std over the episodes."""
        if name not in self.metrics:
            raise KeyError(f"no report '{name}': the task reports " + (", ".join(self.metrics) or "nothing"))
        values = self.metrics[name]
        return float(np.mean(values)), float(np.std(values))

    @property
    def steps(self) -> int:
        """Every environment step simulated, the cut-short episode's included."""
        return sum(self.lengths) + self.cut_steps - sum(self.skipped)

    @property
    def simulated_lengths(self) -> list:
        """Each episode's steps that the simulator took (its length, less what a cycle's
        play-out skipped)."""
        return [n - s for n, s in zip(self.lengths, self.skipped)] if self.skipped else list(self.lengths)

    def as_dict(self) -> dict:
        """``btc eval --json``; ``metrics`` (each report's mean, std and values) only where
        the task reports something."""
        out: dict = {
            "mean": self.mean,
            "std": self.std,
            "episodes": self.episodes,
            "mean_length": self.mean_length,
            "success_rate": self.success_rate,
            "env_id": self.env_id,
            "seed": self.seed,
            "returns": [float(r) for r in self.returns],
        }
        if self.metrics:
            out["metrics"] = {
                name: {"mean": m, "std": s, "values": [float(v) for v in values]}
                for name, values in self.metrics.items()
                for m, s in [self.metric(name) if values else (float("nan"), float("nan"))]
            }
        return out

    def metrics_text(self) -> str:
        """The reports as ``btc eval`` prints them: ``final_x 12.31 ± 0.20``, comma-separated."""
        return ", ".join(f"{name} {m:.2f} ± {s:.2f}" for name in self.metrics for m, s in [self.metric(name)] if self.metrics[name])


def reward_error(reward: float, seed: int, step: int) -> RunError:
    """A strict evaluation's NaN or infinite reward: every return it enters is NaN or
    infinite, and the score with it."""
    what = f"the environment returned a reward of {float(reward)}"
    return RunError(what, "its step must return a finite number: fix the environment's reward").during(seed, step)


def pooled(runs: list) -> Score:
    """One Score of several Scores' episodes (their returns and lengths in order)."""
    returns = [r for run in runs for r in run.returns]
    lengths = [n for run in runs for n in run.lengths]
    rated = [run for run in runs if run.success_rate is not None]
    return Score(
        mean=float(np.mean(returns)),
        std=float(np.std(returns)),
        episodes=len(returns),
        mean_length=float(np.mean(lengths)),
        success_rate=sum(run.success_rate * run.episodes for run in rated) / sum(run.episodes for run in rated) if rated else None,
        returns=returns,
        lengths=lengths,
        metrics={name: [v for run in runs for v in run.metrics.get(name, [])] for name in runs[0].metrics},
        skipped=[n for run in runs for n in (run.skipped or [0] * len(run.lengths))] if any(run.skipped for run in runs) else [],
    )


def quiet_numpy(run):
    """``run`` with numpy's floating-point warnings off: a node body's NaN or infinity (the
    square root of a negative, a division by zero) is btc's to report — a strict
    evaluation stops at it with the node's location, training's conditions fail on it —
    not numpy's to print as a RuntimeWarning from btc's own source."""

    @functools.wraps(run)
    def quiet(*args, **kwargs):
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return run(*args, **kwargs)

    return quiet


@quiet_numpy
def run_episodes(
    policy,
    task,
    episodes: int = 100,
    seed: int = 0,
    env_id: str | None = None,
    max_steps: int | None = None,
    make_env=None,
    batch: bool = True,
    cycles: bool = True,
    progress: Callable[[list, int], None] | None = None,
) -> Score:
    """Episode ``i`` starts from ``env.reset(seed=seed + i)``, so a score is reproducible.
    With ``max_steps``, no more than that many steps are taken in all: the episode the
    limit cuts short is dropped (``episodes`` says how many were counted; ``cut_steps``,
    its steps) and no further one starts.  ``make_env(env_id)`` replaces the task's own
    (a wrapped environment, e.g. one that records video).  A plain tree's episodes run
    side by side (:mod:`.batch`, the same score exactly) unless ``batch`` is false or
    ``max_steps`` or ``make_env`` is given.  A tree without history features whose episode
    comes back to an earlier state of a MiniGrid environment has entered a cycle: the rest
    is played out without the simulator, to the same return, length and reports
    (runtime/cycles.py; ``cycles`` false plays every step), and ``max_steps`` and
    ``Score.steps`` count the steps simulated.  A strict policy's evaluation stops at a
    NaN or infinite reward (:func:`reward_error`).  ``progress(returns, steps)`` is called
    as each episode ends: the returns of those ended so far (in the order they ended) and
    the steps of every episode so far."""
    from .cycles import CycleWatch, watchable
    from .tick import TreePolicy, batchable

    if batch and episodes > 1 and max_steps is None and make_env is None and type(policy) is TreePolicy and batchable(task, policy.root):
        from .batch import run_batch

        return run_batch(task, policy.root, episodes, seed, env_id, cycles=cycles, strict=policy.strict, progress=progress)[0]
    env = (make_env or task.make_env)(env_id)
    memoryless = isinstance(policy, TreePolicy) and len(policy.history) == 0
    watch = CycleWatch(env) if cycles and make_env is None and memoryless and watchable(env) else None
    returns, lengths, successes, skipped = [], [], [], []
    reports = getattr(task, "reports", ())
    metrics: dict = {r.name: [] for r in reports}
    taken = cut = 0
    strict = getattr(policy, "strict", False)
    try:
        for i in range(episodes):
            if max_steps is not None and taken >= max_steps:
                break
            obs, info = env.reset(seed=seed + i)
            policy.reset()
            if watch is not None:
                watch.reset()
            total, length, terminated, truncated, skip = 0.0, 0, False, False, 0
            while not (terminated or truncated):
                if max_steps is not None and taken >= max_steps:
                    cut = length
                    break
                try:
                    action = policy.act(obs)
                except RunError as e:
                    raise e.during(seed + i, length + 1) from None
                obs, reward, terminated, truncated, info = env.step(action)
                if strict and not math.isfinite(reward):
                    raise reward_error(reward, seed + i, length + 1)
                total += float(reward)
                length += 1
                taken += 1
                if watch is not None and not (terminated or truncated):
                    ending = watch.step(reward, obs, info)
                    if ending is not None:  # a cycle until the time limit
                        total, skip = ending.returned(total), ending.steps
                        length += skip
                        obs, info, truncated = ending.obs, ending.info, True
                        if hasattr(policy, "ticks"):  # a CountingPolicy: the played-out ticks count
                            policy.ticks += skip
            if cut:
                break
            returns.append(total)
            lengths.append(length)
            skipped.append(skip)
            if progress is not None:
                progress(returns, sum(lengths))
            if task.success is not None:
                successes.append(task.success(total, terminated))
            try:
                for r in reports:
                    metrics[r.name].append(r.value(obs, info, total, length))
            except RunError as e:
                raise e.during(seed + i) from None
    finally:
        env.close()
    return episodes_score(task, returns, lengths, successes, metrics, env_id, seed, cut, skipped)


def episodes_score(
    task, returns: list, lengths: list, successes: list, metrics: dict, env_id, seed: int, cut: int = 0, skipped: list | None = None
) -> Score:
    """The Score of counted episodes (their returns, lengths and successes in order;
    ``skipped``, the steps of each that a cycle's play-out took without the simulator)."""
    if not returns:
        return Score(float("nan"), float("nan"), 0, float("nan"), None, [], [], cut, env_id or task.env_id, seed, metrics)
    return Score(
        mean=float(np.mean(returns)),
        std=float(np.std(returns)),
        episodes=len(returns),
        mean_length=float(np.mean(lengths)),
        success_rate=float(np.mean(successes)) if successes else None,
        returns=returns,
        lengths=lengths,
        cut_steps=cut,
        env_id=env_id or task.env_id,
        seed=seed,
        metrics=metrics,
        skipped=list(skipped) if skipped and any(skipped) else [],
    )
