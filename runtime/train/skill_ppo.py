"""Training a skill: PPO for an MLP Gaussian policy in one environment, CleanRL's
continuous-action recipe (``ppo_continuous_action.py``): 2048-step rollouts, GAE, 10
epochs of 32 minibatches, clipped surrogate and value losses, Adam at 3e-4 decaying
linearly, gradients clipped at 0.5, observations normalised by running statistics and
rewards scaled by the running std of the discounted return.  Unlike CleanRL, an episode
cut off by its time limit bootstraps from the critic's value of its last state, and the
observation statistics live in the policy (its frozen normaliser) and move only between
updates, so each rollout is collected and learned from by one function: the stored
log-probabilities stay exact.

The synthesis PPO (``ppo.py``) trains a derivation graph with its own settings; a skill
is an ordinary MLP policy, so it gets the ordinary recipe, whose settings the manifest
records (:data:`RECIPE`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..skills import SkillSpec
from .skill_weights import SkillPolicy


@dataclass(frozen=True)
class Recipe:
    """PPO's settings for skills (CleanRL's for MuJoCo); the manifest records them."""

    rollout: int = 2048  # environment steps per update (fewer where the budget is smaller)
    epochs: int = 10
    minibatches: int = 32
    lr: float = 3e-4  # decaying linearly to 0
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    critic_hidden: tuple = (64, 64)


RECIPE = Recipe()
EVAL_EPISODES = 10  # the score: the trained skill's own action (the mean), not training
EVAL_SEED = 1_000_000  # evaluation episode i resets with seed EVAL_SEED + i


@dataclass
class Trained:
    """A trained skill's policy, the training steps it took and its score: the declared
    reward's return (and the environment's own) over :data:`EVAL_EPISODES` episodes."""

    policy: SkillPolicy
    steps: int
    seconds: float
    score_mean: float
    score_std: float
    env_return_mean: float
    env_return_std: float
    episodes: int


class _RunningStats:
    """Running mean and variance (Chan's parallel update), as gymnasium's normalisers."""

    def __init__(self, shape: tuple):
        self.mean, self.var, self.count = np.zeros(shape), np.ones(shape), 1e-4

    def update(self, batch: np.ndarray) -> None:
        mean, var, n = batch.mean(0), batch.var(0), batch.shape[0]
        delta, total = mean - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + var * n + delta**2 * self.count * n / total) / total
        self.count = total


def _critic(spec: SkillSpec) -> nn.Module:
    widths = (spec.in_size, *RECIPE.critic_hidden, 1)
    layers: list = []
    for i, (a, b) in enumerate(zip(widths, widths[1:])):
        layer = nn.Linear(a, b)
        nn.init.orthogonal_(layer.weight, 1.0 if i == len(widths) - 2 else float(np.sqrt(2)))
        nn.init.zeros_(layer.bias)
        layers += [layer, nn.Tanh()]
    return nn.Sequential(*layers[:-1])


def train(spec: SkillSpec, progress: Callable[[int, float | None], None] | None = None) -> Trained:
    """Train ``spec``'s policy for at most ``spec.steps`` environment steps (whole
    rollouts), then score it; ``progress(steps, mean_return)`` follows each update
    (the declared reward's mean return over the episodes that ended in it, or None)."""
    hp = RECIPE
    torch.set_num_threads(1)  # small matrices: threads cost more than they save (as ppo.py)
    torch.manual_seed(spec.seed)
    rollout = min(hp.rollout, spec.steps)
    updates = spec.steps // rollout
    minibatch = max(1, rollout // hp.minibatches)
    policy, critic = SkillPolicy(spec), _critic(spec)
    params = [*policy.parameters(), *critic.parameters()]
    optimizer = torch.optim.Adam(params, lr=hp.lr, eps=1e-5, foreach=True)
    gamma, lam = hp.gamma, hp.gae_lambda
    obs_stats, ret_stats = _RunningStats((spec.in_size,)), _RunningStats(())
    discounted = 0.0
    env = spec.make_env()
    env.action_space.seed(spec.seed)
    obs, _ = env.reset(seed=spec.seed)
    episode_return, started = 0.0, time.perf_counter()
    x = np.zeros((rollout, spec.in_size))
    acts = np.zeros((rollout, spec.n_act))
    logps, rewards, dones, values = (np.zeros(rollout) for _ in range(4))
    for update in range(updates):
        for group in optimizer.param_groups:
            group["lr"] = hp.lr * (1.0 - update / updates)
        finished: list = []
        for t in range(rollout):
            x[t] = spec.observe(obs).reshape(-1)
            with torch.no_grad():
                xt = torch.as_tensor(x[t : t + 1], dtype=torch.float32)
                dist = policy.distribution(xt)
                action = dist.sample()
                logps[t] = float(dist.log_prob(action).sum())
                values[t] = float(critic(policy.normalise(xt)))
            acts[t] = action.numpy()[0]
            obs, step_reward, terminated, truncated, _ = env.step(acts[t])
            reward = float(step_reward)
            episode_return += reward
            discounted = discounted * gamma + reward
            ret_stats.update(np.asarray([discounted]))
            scaled = float(np.clip(reward / np.sqrt(ret_stats.var + 1e-8), -10, 10))
            if truncated and not terminated:  # cut off by the time limit: the rest of the episode is the critic's guess
                with torch.no_grad():
                    last = torch.as_tensor(spec.observe(obs).reshape(1, -1), dtype=torch.float32)
                    scaled += gamma * float(critic(policy.normalise(last)))
            rewards[t], dones[t] = scaled, float(terminated or truncated)
            if terminated or truncated:
                finished.append(episode_return)
                episode_return, discounted = 0.0, 0.0
                obs, _ = env.reset()
        with torch.no_grad():
            last = torch.as_tensor(spec.observe(obs).reshape(1, -1), dtype=torch.float32)
            next_value = float(critic(policy.normalise(last)))
        advantages = np.zeros(rollout)
        gae = 0.0
        for t in reversed(range(rollout)):
            following = next_value if t == rollout - 1 else values[t + 1]
            live = 1.0 - dones[t]
            delta = rewards[t] + gamma * following * live - values[t]
            gae = delta + gamma * lam * live * gae
            advantages[t] = gae
        _update(policy, critic, optimizer, params, x, acts, logps, advantages, advantages + values, minibatch)
        obs_stats.update(x)
        policy.obs_mean.copy_(torch.as_tensor(obs_stats.mean, dtype=torch.float32))
        policy.obs_var.copy_(torch.as_tensor(obs_stats.var, dtype=torch.float32))
        if progress is not None:
            progress((update + 1) * rollout, float(np.mean(finished)) if finished else None)
    env.close()
    seconds = time.perf_counter() - started
    declared, own = score(spec, policy)
    return Trained(
        policy,
        updates * rollout,
        seconds,
        float(np.mean(declared)),
        float(np.std(declared)),
        float(np.mean(own)),
        float(np.std(own)),
        len(declared),
    )


def _update(policy, critic, optimizer, params, x, acts, logps, advantages, returns, minibatch: int) -> None:
    """PPO's epochs over one rollout: shuffled minibatches, normalised advantages."""
    hp = RECIPE
    xs, a = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(acts, dtype=torch.float32)
    old_logp, adv = torch.as_tensor(logps, dtype=torch.float32), torch.as_tensor(advantages, dtype=torch.float32)
    ret = torch.as_tensor(returns, dtype=torch.float32)
    n = len(x)
    for _ in range(hp.epochs):
        order = torch.randperm(n)
        for start in range(0, n, minibatch):
            idx = order[start : start + minibatch]
            dist = policy.distribution(xs[idx])
            ratio = torch.exp(dist.log_prob(a[idx]).sum(-1) - old_logp[idx])
            mb_adv = adv[idx]
            if len(idx) > 1:
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
            clip = hp.clip
            policy_loss = torch.max(-mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
            value_loss = 0.5 * ((critic(policy.normalise(xs[idx])).squeeze(-1) - ret[idx]) ** 2).mean()
            loss = policy_loss + hp.value_coef * value_loss
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, hp.max_grad_norm)
            optimizer.step()


def score(spec: SkillSpec, policy: SkillPolicy, episodes: int = EVAL_EPISODES) -> tuple:
    """The skill acting with its mean action (clipped, as in an expression) for
    ``episodes`` episodes: (declared reward's returns, the environment's own returns)."""
    env = spec.make_env()
    declared, own = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        total, env_total, done = 0.0, 0.0, False
        while not done:
            with torch.no_grad():
                mean = policy(torch.as_tensor(spec.observe(obs).reshape(1, -1), dtype=torch.float32)).numpy()[0]
            obs, reward, terminated, truncated, info = env.step(np.clip(mean, spec.low, spec.high))
            total, env_total, done = total + float(reward), env_total + info["env_reward"], terminated or truncated
        declared.append(total)
        own.append(env_total)
    env.close()
    return declared, own
