"""Scoring a policy: many episodes, mean ± std of the return, mean length, success rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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

    @property
    def steps(self) -> int:
        """Every environment step taken, the cut-short episode's included."""
        return sum(self.lengths) + self.cut_steps

    def as_dict(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "episodes": self.episodes,
            "mean_length": self.mean_length,
            "success_rate": self.success_rate,
            "env_id": self.env_id,
            "seed": self.seed,
            "returns": [float(r) for r in self.returns],
        }


def run_episodes(
    policy, task, episodes: int = 100, seed: int = 0, env_id: str | None = None, max_steps: int | None = None, make_env=None
) -> Score:
    """Episode ``i`` starts from ``env.reset(seed=seed + i)``, so a score is reproducible.
    With ``max_steps``, no more than that many steps are taken in all: the episode the
    limit cuts short is dropped (``episodes`` says how many were counted; ``cut_steps``,
    its steps) and no further one starts.  ``make_env(env_id)`` replaces the task's own
    (a wrapped environment, e.g. one that records video)."""
    env = (make_env or task.make_env)(env_id)
    returns, lengths, successes = [], [], []
    taken = cut = 0
    try:
        for i in range(episodes):
            if max_steps is not None and taken >= max_steps:
                break
            obs, _ = env.reset(seed=seed + i)
            policy.reset()
            total, length, terminated, truncated = 0.0, 0, False, False
            while not (terminated or truncated):
                if max_steps is not None and taken >= max_steps:
                    cut = length
                    break
                obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
                total += float(reward)
                length += 1
                taken += 1
            if cut:
                break
            returns.append(total)
            lengths.append(length)
            if task.success is not None:
                successes.append(task.success(total, terminated))
    finally:
        env.close()
    if not returns:
        return Score(float("nan"), float("nan"), 0, float("nan"), None, [], [], cut, env_id or task.env_id, seed)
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
    )
