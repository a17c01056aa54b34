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

    def as_dict(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "episodes": self.episodes,
            "mean_length": self.mean_length,
            "success_rate": self.success_rate,
        }


def run_episodes(policy, task, episodes: int = 100, seed: int = 0, env_id: str | None = None) -> Score:
    """Episode ``i`` starts from ``env.reset(seed=seed + i)``, so a score is reproducible."""
    env = task.make_env(env_id)
    returns, lengths, successes = [], [], []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            policy.reset()
            total, length, terminated, truncated = 0.0, 0, False, False
            while not (terminated or truncated):
                obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
                total += float(reward)
                length += 1
            returns.append(total)
            lengths.append(length)
            if task.success is not None:
                successes.append(task.success(total, terminated))
    finally:
        env.close()
    return Score(
        mean=float(np.mean(returns)),
        std=float(np.std(returns)),
        episodes=episodes,
        mean_length=float(np.mean(lengths)),
        success_rate=float(np.mean(successes)) if successes else None,
        returns=returns,
        lengths=lengths,
    )
