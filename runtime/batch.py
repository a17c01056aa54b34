"""Scoring trees over many episodes at once: ``width`` environments side by side, the
tree ticked for all of them in one batched pass (:class:`~.tick.BatchPolicy`).

Episode ``i`` still starts from ``reset(seed=seed + i)`` and its actions are the one-row
interpreter's, bit for bit, so a score is :func:`~.evaluate.run_episodes`'s exactly: the
same returns, lengths, successes and reports, in episode order.  What changes is the cost:
a tick of the Python interpreter costs tens of microseconds whatever the batch, so ticking
32 episodes in one pass divides the tree's share of an evaluation by about 32.
:func:`run_population` does the same for several trees of one shape at once (polishing's
candidates: one structure, a parameter vector each), each row running its own tree.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cycles import CycleWatch, watchable
from .evaluate import Score, episodes_score, quiet_numpy, reward_error
from .task import RunError
from .tick import BatchPolicy

WIDTH = 32  # environments side by side


@dataclass
class _Episode:
    total: float = 0.0
    length: int = 0
    success: bool | None = None
    metrics: dict = field(default_factory=dict)
    skipped: int = 0  # steps played out without the simulator (a cycle's; runtime/cycles.py)


def _run_jobs(
    task,
    root,
    jobs: list,
    env_id: str | None,
    width: int,
    count: bool = False,
    trees: list | None = None,
    cycles: bool = True,
    strict: bool = False,
    progress: Callable[[list, int], None] | None = None,
):
    """Run every job ``(tree index, seed)`` — one episode from ``reset(seed)`` of
    ``trees[index]`` (or of ``root``) — ``width`` at a time; their results in job order,
    and the policy.  A memoryless tree's episode that enters a cycle is played out
    without the simulator (runtime/cycles.py; ``cycles`` false plays every step); with ``count``, its played-out ticks count
    in ``policy.ticks`` but not in the nodes' counts, since they repeat ticks already
    counted (pruning asks only which nodes never ran); ``strict``: a NaN in a tick raises
    (:class:`~.tick.BatchPolicy`), naming the episode and step, and so does a NaN reward.
    ``progress(returns, steps)``: as each episode ends, the returns of those ended so far
    and the steps of every episode so far."""
    width = max(1, min(width, len(jobs)))
    policy = BatchPolicy(task, root, width, count=count, population=trees is not None, strict=strict)
    reports = getattr(task, "reports", ())
    envs = [task.make_env(env_id) for _ in range(width)]
    watches = [CycleWatch(env) for env in envs] if cycles and len(policy.history) == 0 and watchable(envs[0]) else None
    results = [_Episode() for _ in jobs]
    job = np.full(width, -1)  # which job each slot runs; -1: none
    obs: list = [None] * width
    started = 0
    ended: list = []  # the returns of the episodes ended so far, and the steps of all, for progress
    taken = 0

    def during(e: RunError, index: int, next_step: bool = False) -> RunError:
        """``e`` said to have happened in job ``index``'s episode (in its next step)."""
        return e.during(jobs[index][1], results[index].length + 1 if next_step else None)

    def start(slot: int) -> None:
        nonlocal started
        job[slot] = started
        tree, seed = jobs[started]
        if trees is not None:
            policy.load(slot, trees[tree])
        obs[slot], _ = envs[slot].reset(seed=seed)
        if watches is not None:
            watches[slot].reset()
        started += 1

    try:
        for slot in range(width):
            start(slot)
        policy.reset(np.arange(width))
        while (job >= 0).any():
            rows = np.flatnonzero(job >= 0)
            try:
                actions = policy.act(np.stack(obs), rows)
            except RunError as e:
                raise (e if e.row is None else during(e, int(job[e.row]), next_step=True)) from None
            fresh = []
            for slot, action in zip(rows.tolist(), actions):
                r = results[int(job[slot])]
                obs[slot], reward, terminated, truncated, info = envs[slot].step(int(action) if task.action.discrete else action)
                if strict and not math.isfinite(reward):
                    raise reward_error(reward, jobs[int(job[slot])][1], r.length + 1)
                r.total += float(reward)
                r.length += 1
                if watches is not None and not (terminated or truncated):
                    ending = watches[slot].step(reward, obs[slot], info)
                    if ending is not None:  # a cycle until the time limit
                        r.total = ending.returned(r.total)
                        r.length += ending.steps
                        r.skipped += ending.steps
                        taken += ending.steps
                        policy.ticks += ending.steps
                        obs[slot], info, truncated = ending.obs, ending.info, True
                taken += 1
                if terminated or truncated:
                    if task.success is not None:
                        r.success = task.success(r.total, terminated)
                    try:
                        r.metrics = {rep.name: rep.value(obs[slot], info, r.total, r.length) for rep in reports}
                    except RunError as e:
                        raise during(e, int(job[slot])) from None
                    if progress is not None:
                        ended.append(r.total)
                        progress(ended, taken)
                    if started < len(jobs):
                        start(slot)
                        fresh.append(slot)
                    else:
                        job[slot] = -1
            if fresh:
                policy.reset(np.asarray(fresh))
    finally:
        for env in envs:
            env.close()
    return results, policy


def _score(task, runs: list, seed: int, env_id: str | None) -> Score:
    successes = [r.success for r in runs] if task.success is not None else []
    metrics = {rep.name: [r.metrics[rep.name] for r in runs] for rep in getattr(task, "reports", ())}
    return episodes_score(
        task, [r.total for r in runs], [r.length for r in runs], successes, metrics, env_id, seed, skipped=[r.skipped for r in runs]
    )


def run_batch(
    task,
    root,
    episodes: int,
    seed: int = 0,
    env_id: str | None = None,
    width: int = WIDTH,
    count: bool = False,
    cycles: bool = True,
    strict: bool = False,
    progress: Callable[[list, int], None] | None = None,
):
    """Episodes ``0 … episodes - 1`` of ``root`` (as ``run_episodes(TreePolicy(task,
    root, strict), task, episodes, seed, env_id)`` runs them, ``episodes`` ≥ 1).  Returns
    (Score, the policy: its ``counts`` and ``ticks`` when ``count``)."""
    jobs = [(0, seed + i) for i in range(episodes)]
    runs, policy = _run_jobs(task, root, jobs, env_id, width, count, cycles=cycles, strict=strict, progress=progress)
    return _score(task, runs, seed, env_id), policy


@quiet_numpy
def run_population(task, trees: list, episodes: int, seed: int, width: int = WIDTH) -> list:
    """Each of ``trees`` (one shape, parameters of their own) over episodes ``seed …
    seed + episodes - 1``: one Score per tree, as ``run_episodes`` gives it for that tree."""
    jobs = [(t, seed + i) for t in range(len(trees)) for i in range(episodes)]
    runs, _ = _run_jobs(task, trees[0], jobs, None, width, trees=trees)
    return [_score(task, runs[t * episodes : (t + 1) * episodes], seed, None) for t in range(len(trees))]
