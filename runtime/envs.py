"""Making environments for a task: gymnasium ids as they are, and btc's adapters."""

from __future__ import annotations


def make_env(adapter: str, env_id: str, kwargs: dict):
    import gymnasium as gym

    if adapter == "gym":
        return gym.make(env_id, **kwargs)
    raise ValueError(f"unknown environment adapter {adapter!r}")


def known_ids() -> list:
    import gymnasium as gym

    return sorted(gym.registry.keys())
