"""PPO over the derivation graph (paper eq. 2–4), in the CleanRL manner: one file, read top
to bottom — settings, critic, rollout, GAE, update.

It is in-house because the policy has two parameter groups: the architecture weights ω
and the node parameters θ (with the log-std), each with its own Adam, stepped in
alternating phases (``alternate`` minibatch steps each; 0 steps both together; with
``arch_lr = 0`` there is no ω to train and θ steps every minibatch).  The critic is a
small MLP on the observation; it steps with every policy minibatch, or, with
``critic_minibatches = N``, is fitted on its own after the policy's epochs, N minibatches
an epoch — the policy's full-batch steps are few (10–20 an update), too few for a critic
to track returns in the hundreds (Pendulum).  With ``normalize`` the critic reads the
observation standardised by running statistics and learns returns of rewards scaled by
the discounted return's running std (SB3's VecNormalize); the reported returns stay raw.

With ``precondition`` every node parameter's Adam step is multiplied, elementwise, by
1 / RMS of its node output's gradient with respect to it over the states seen so far
(:meth:`PPOTrainer._step_scales`): a step moves every node's output by about the learning
rate, whatever the scales of the inputs the node reads.

Exploration noise on continuous actions can be correlated in time
(``noise_correlation`` ρ): ε_t = ρ ε_{t−1} + √(1−ρ²) η_t, restarted each episode, so
each step's noise is still N(0, 1) — the stored log-probabilities are the Gaussian's, as
for independent noise — but a push lasts about 1/(1−ρ) steps.  Swing-up tasks need that
(Pendulum: independent noise averages out before it pumps any energy), as gSDE provides
SB3's PPO.  Or it can be coloured (``noise_color`` β): each episode's noise is one sequence
whose spectrum falls as 1/f^β (:mod:`.noise`; 1 is pink), every step again N(0, 1); ρ > 0
takes precedence.

Environments are gymnasium vector envs in NEXT_STEP autoreset mode: the step after an
episode ends returns the next episode's first observation, ignores the action and is no
transition, so it is masked out of GAE and the loss.  The observation that step was taken
from is the previous episode's final one, and its critic value is what a truncated episode
bootstraps from.

A trainer can be stopped between updates and resumed exactly (:meth:`PPOTrainer.state_dict`,
``run(resume=...)``): the weights, optimizers, RNG and counters are saved as they are; the
environments, which gymnasium gives no state of, are rebuilt by replaying each one's
current episode — its reset (seed, or the generator state it was reset from) and the
actions since — and checked against the observation they had.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import nn

from ..features import HistoryFeatures
from .checkpoint import CheckpointError
from .config import SynthConfig
from .finite import NonFinite, culprit, finite, gradient_culprit, kinds
from .noise import colored_step
from .optim import adam_step, clip_grad_norm, zero_grad
from .soft import SoftGraph, _batch_size
from .torch_ops import torch_ops


@dataclass(frozen=True)
class PPOConfig:
    """What one PPO run reads: a stage's budget and the search settings of a
    :class:`~btc.runtime.train.config.SynthConfig` (whose fields document them; the
    defaults live there only)."""

    steps: int  # environment steps (all envs together)
    seed: int
    envs: int
    rollout: int  # steps per env per update
    lr: float  # θ
    log_std_lr: float
    arch_lr: float  # ω
    critic_lr: float
    gamma: float
    gae_lambda: float
    epochs: int
    minibatches: int
    clip: float
    entropy: float
    arch_entropy: float
    arch_wait: int
    temperature: float
    alternate: int
    anneal: int
    grad_clip: float
    log_std: float
    critic_hidden: int
    critic_minibatches: int
    noise_correlation: float
    noise_color: float
    precondition: int
    normalize: int
    keep_states: int = 0  # the recent rollouts kept (trainer.recent) hold at least this many states; 0: none

    @classmethod
    def of(cls, config: SynthConfig, steps: int | None = None, **overrides) -> PPOConfig:
        """The search's PPO run (``steps`` defaults to ``config.search``); ``overrides``
        replace settings by name (fine-tuning's learning rate, temperature, …)."""
        values = {f.name: getattr(config, f.name) for f in fields(cls) if f.name not in ("steps", "keep_states")}
        values.update(overrides)
        return cls(steps=config.search if steps is None else steps, **values)


@dataclass
class Update:
    """What one PPO update reports."""

    update: int
    step: int  # environment steps so far
    mean_return: float  # over the episodes finished in the last few updates (nan: none yet)
    episodes: int  # episodes finished so far
    arch_entropy: float  # mean entropy of ω's softmax, nats
    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    seconds: float
    finished: tuple = ()  # the returns of the episodes that ended in this update, in order

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def make_critic(obs_dim: int, hidden: int) -> nn.Module:
    def layer(i, o, std=np.sqrt(2)):
        lin = nn.Linear(i, o)
        nn.init.orthogonal_(lin.weight, std)
        nn.init.zeros_(lin.bias)
        return lin

    return nn.Sequential(layer(obs_dim, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(), layer(hidden, 1, 1.0))


def make_envs(task, n: int):
    import gymnasium as gym

    return gym.vector.SyncVectorEnv([lambda: task.make_env() for _ in range(n)], autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)


def gae(rewards, values, next_value, terminated, dones, valid, gamma: float, lam: float):
    """Generalised advantage estimation over a rollout [T, N] with NEXT_STEP autoreset.

    ``values[t]`` is V(obs_t); ``next_value`` is V of the observation after the last step.
    A step that ends an episode (``dones``) bootstraps from V of the observation it
    returned — the final one, which is the next row's ``values`` — unless it
    ``terminated``; the advantage does not flow back across it.  Invalid rows (the reset
    steps) get advantage 0.  Returns (advantages, returns)."""
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    last = np.zeros_like(rewards[0])
    for t in reversed(range(T)):
        nv = next_value if t == T - 1 else values[t + 1]
        delta = rewards[t] + gamma * nv * (1.0 - terminated[t]) - values[t]
        last = (delta + gamma * lam * (1.0 - dones[t]) * last) * valid[t]
        adv[t] = last
    return adv, adv + values


class PPOTrainer:
    """``for update in trainer.run(): …`` trains until ``config.steps`` environment steps,
    yielding after every update; stop early by breaking out of the loop.  ``trainer.best``
    is the state dict of the update with the best recent mean return so far."""

    def __init__(self, graph, task, config: PPOConfig, model: SoftGraph | None = None):
        torch.set_num_threads(1)
        torch.manual_seed(config.seed)
        self.graph, self.task, self.cfg = graph, task, config
        self.model = model or SoftGraph(graph, task, config.temperature, seed=config.seed, log_std=config.log_std)
        self.model.temperature = config.temperature
        self.critic = make_critic(int(np.prod(task.obs_shape)), config.critic_hidden)
        adam = lambda params, lr: torch.optim.Adam(params, lr=lr, eps=1e-5, foreach=True)  # noqa: E731
        theta = self.model.node_parameters()
        if self.model.log_std.numel():  # the Gaussian's log-std steps at its own rate
            self.opt_theta = adam([{"params": theta[:-1]}, {"params": theta[-1:], "lr": config.log_std_lr}], config.lr)
        else:
            self.opt_theta = adam(theta, config.lr)
        self.opt_omega = adam(self.model.arch_parameters(), config.arch_lr)
        self.opt_critic = adam(self.critic.parameters(), config.critic_lr)
        self.features = HistoryFeatures([(s.node, s.args) for s in graph.sites])
        self.best: dict | None = None
        self.best_return = -np.inf
        n_theta = len(self.model.node_parameters()) - (1 if self.model.log_std.numel() else 0)
        self.effect = Moments.of([p.shape for p in self.model.node_parameters()[:n_theta]])  # E[(∂out/∂θ)²], elementwise
        self.obs_stats = Moments.of([task.obs_shape])  # the critic's input standardisation
        self.return_stats = Moments.of([()])  # the discounted return's variance: the reward scale
        self.returns: list = []  # every finished episode's return, in order
        self.informed = False  # has any step told actions apart: a termination, or a reward unlike the first?
        self.first_reward: float | None = None
        self._at: tuple | None = None  # (update, envs' state, seconds) between two updates of run()
        self._state: _EnvState | None = None  # the envs' state in run()
        self._resumed_steps = 0  # the steps of the run resumed from, until its envs are replayed
        self.recent: list[Rollouts] = []  # the last rollouts, oldest first, holding ≥ config.keep_states states

    # ---- the policy on a batch ------------------------------------------------------
    def _value(self, obs: torch.Tensor, hist: dict) -> torch.Tensor:
        return self.model(self.task.input_values(obs, torch_ops()), hist)

    @property
    def steps(self) -> int:
        """Valid environment steps so far, those of a rollout that a stop cut short included
        (and those of the run resumed from, where a stop came while its envs replayed)."""
        return self._resumed_steps if self._state is None else self._state.steps

    @property
    def n_updates(self) -> int:
        """Whole updates within the step budget."""
        return self.cfg.steps // (self.cfg.envs * self.cfg.rollout)

    # ---- the loop -------------------------------------------------------------------
    def run(self, resume: dict | None = None):
        """Train, yielding after every update.  ``resume``: a :meth:`state_dict` taken
        between two updates of a run with the same settings; training goes on from it as
        if it had never stopped."""
        cfg = self.cfg
        n_updates = self.n_updates
        envs = make_envs(self.task, cfg.envs)
        dtype = torch.get_default_dtype()
        try:
            self._resumed_steps = 0 if resume is None else int(resume["envs"]["steps"])
            state = self._state = self.start(envs) if resume is None else self._restore(envs, resume)
            first = 1 if resume is None else resume["update"] + 1
            start = time.time() - (0.0 if resume is None else resume["seconds"])
            reported = len(self.returns)  # episodes already reported in an Update
            for update in range(first, n_updates + 1):
                if cfg.anneal:
                    frac = 1.0 - (update - 1) / n_updates
                    for opt, rates in (
                        (self.opt_theta, (cfg.lr, cfg.log_std_lr)),
                        (self.opt_omega, (cfg.arch_lr,)),
                        (self.opt_critic, (cfg.critic_lr,)),
                    ):
                        for group, lr in zip(opt.param_groups, rates):
                            group["lr"] = frac * lr
                buf = self.collect(envs, state)
                if cfg.normalize:
                    self._normalize(buf, state)
                with torch.no_grad():
                    next_value = self._critic(torch.as_tensor(state.obs, dtype=dtype)).squeeze(-1).numpy()
                adv, ret = gae(buf.rewards, buf.values, next_value, buf.terminated, buf.dones, buf.valid, cfg.gamma, cfg.gae_lambda)
                stats = self._learn(buf, adv, ret, update, state.steps)
                self._keep(buf)
                finished = tuple(self.returns[reported:])
                reported = len(self.returns)
                recent = self.returns[-max(10, 2 * cfg.envs) :]
                mean_return = float(np.mean(recent)) if recent else float("nan")
                if recent and mean_return >= self.best_return:
                    self.best_return = mean_return
                    self.best = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
                self._at = (update, state, time.time() - start)
                yield Update(
                    update=update,
                    step=state.steps,
                    mean_return=mean_return,
                    episodes=len(self.returns),
                    arch_entropy=float(self.model.arch_entropy().detach()),
                    seconds=time.time() - start,
                    finished=finished,
                    **stats,
                )
                self._at = None
        finally:
            envs.close()

    def _keep(self, buf: _Buffer) -> None:
        if self.cfg.keep_states <= 0:
            return
        self.recent.append(Rollouts(buf.obs, buf.first, buf.valid, buf.hist))
        while len(self.recent) > 1 and sum(r.states for r in self.recent[1:]) >= self.cfg.keep_states:
            self.recent.pop(0)

    def rollouts(self) -> Rollouts | None:
        """The kept rollouts as one, in order (None: none kept)."""
        return Rollouts.joined(self.recent) if self.recent else None

    def state_dict(self) -> dict:
        """Where training stands after the update just yielded by :meth:`run` — every
        weight, optimizer state, RNG state and counter, and what rebuilds the
        environments — as tensors and plain values (``torch.load(weights_only=True)``
        reads it back)."""
        if self._at is None:
            raise RuntimeError("state_dict() is taken between two updates of run()")
        update, state, seconds = self._at
        return {
            "update": update,
            "seconds": seconds,
            "model": self.model.state_dict(),
            "temperature": self.model.temperature,
            "action_temperature": self.model.action_temperature,
            "critic": self.critic.state_dict(),
            "opt_theta": self.opt_theta.state_dict(),
            "opt_omega": self.opt_omega.state_dict(),
            "opt_critic": self.opt_critic.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "returns": list(self.returns),
            "informed": self.informed,
            "first_reward": self.first_reward,
            "best": self.best,
            "best_return": float(self.best_return),
            "effect": self.effect.state_dict(),
            "obs_stats": self.obs_stats.state_dict(),
            "return_stats": self.return_stats.state_dict(),
            "features": [None if v is None else torch.from_numpy(np.array(v)) for v in self.features.state],
            "envs": state.snapshot(),
            "recent": [r.state_dict() for r in self.recent],
        }

    def _restore(self, envs, saved: dict) -> _EnvState:
        self.model.load_state_dict(saved["model"])
        self.model.temperature = saved["temperature"]
        self.model.action_temperature = saved["action_temperature"]
        self.critic.load_state_dict(saved["critic"])
        for opt, key in ((self.opt_theta, "opt_theta"), (self.opt_omega, "opt_omega"), (self.opt_critic, "opt_critic")):
            opt.load_state_dict(saved[key])
        torch.set_rng_state(saved["torch_rng"])
        self.returns = list(saved["returns"])
        self.informed, self.first_reward = saved["informed"], saved["first_reward"]
        self.best, self.best_return = saved["best"], saved["best_return"]
        for stats in ("effect", "obs_stats", "return_stats"):
            getattr(self, stats).load_state_dict(saved[stats])
        self.features.state = [None if v is None else v.numpy().copy() for v in saved["features"]]
        self.recent = [Rollouts.of(r) for r in saved.get("recent", [])]
        return _EnvState.restore(envs, saved["envs"], self.cfg.seed, self.task)

    def start(self, envs) -> _EnvState:
        obs, _ = envs.reset(seed=self.cfg.seed)
        self.features.reset()
        return _EnvState(obs, envs.num_envs, self.cfg.seed, episode_limit(envs))

    def collect(self, envs, state: _EnvState) -> _Buffer:
        """``cfg.rollout`` steps of every env with the current policy.  A row is *valid*
        unless it is a NEXT_STEP reset step; history features restart where an
        observation is an episode's first."""
        task, dtype = self.task, torch.get_default_dtype()
        buf = _Buffer(self.cfg.rollout, envs.num_envs, task)
        for t in range(self.cfg.rollout):
            self.features.reset(state.first)
            hist = self.features.step(task.input_values(state.obs)) if len(self.features) else {}
            obs_t = torch.as_tensor(state.obs, dtype=dtype)
            inputs, hist_t = task.input_values(obs_t, torch_ops()), {k: torch.as_tensor(v, dtype=dtype) for k, v in hist.items()}
            with torch.inference_mode():
                policy = self.model(inputs, hist_t)
                if not torch.isfinite(policy).all():
                    what, node = culprit(self.model, inputs, hist_t)
                    raise NonFinite(what, state.steps, node)
                action, logp = self.model.sample(policy, self._noise(policy, state))
                value = self._critic(obs_t).squeeze(-1)
            a = action.numpy()
            env_action = a if task.action.discrete else task.action.to_env(a)
            state.record(envs, env_action)
            next_obs, reward, term, trunc, _ = envs.step(env_action)
            if not (finite(reward) and finite(next_obs)):
                bad = "reward" if not finite(reward) else "observation"
                raise NonFinite(f"the environment returned {kinds(reward if bad == 'reward' else next_obs)} in its {bad}", state.steps)
            valid = ~state.autoreset
            done = (term | trunc) & valid
            if not self.informed:
                self._look_for_signal(reward[valid], term & valid)
            buf.put(t, state.obs, hist, a, logp.numpy(), value.numpy(), reward * valid, term & valid, done, valid)
            buf.first[t] = state.first
            buf.raw_rewards[t] = reward * valid
            state.ep_return += reward * valid
            for i in np.flatnonzero(done):
                self.returns.append(float(state.ep_return[i]))
                state.ep_return[i] = 0.0
            state.first, state.autoreset = state.autoreset, done
            state.obs = next_obs
            state.steps += int(valid.sum())
        return buf

    def _noise(self, mean: torch.Tensor, state: _EnvState) -> torch.Tensor | None:
        """This step's standard-normal exploration noise on continuous actions where it is
        correlated (``noise_correlation``) or coloured (``noise_color``); None where each
        step draws its own (the Gaussian's own sampling)."""
        rho, beta = self.cfg.noise_correlation, self.cfg.noise_color
        if self.task.action.discrete or (rho == 0 and beta == 0):
            return None
        if rho == 0:
            state.noise, state.noise_position, step = colored_step(
                state.noise, state.noise_position, state.first, beta, tuple(mean.shape), state.episode_limit
            )
            return step.to(mean.dtype)
        fresh = torch.randn(mean.shape, dtype=mean.dtype)
        if state.noise is None:
            state.noise = fresh
        going = torch.as_tensor(~state.first).unsqueeze(-1)  # an episode's first step starts afresh
        state.noise = torch.where(going, rho * state.noise + (1 - rho**2) ** 0.5 * fresh, fresh)
        return state.noise

    def _look_for_signal(self, rewards: np.ndarray, terminated: np.ndarray) -> None:
        """Until some step terminates an episode or pays a reward unlike the first one, every
        return is the same whatever the policy does (a constant reward a step, episodes cut
        by the time limit only), and every advantage is the critic's noise, which PPO's
        normalisation scales up to full-size steps.  With ``arch_wait`` ω sits those out —
        on Acrobot its entropy otherwise halved in 40,000 steps of −500 episodes — while θ
        steps: its drift on the noise is the exploration that finds the first signal."""
        if rewards.size and self.first_reward is None:
            self.first_reward = float(rewards[0])
        self.informed = bool(terminated.any()) or bool(rewards.size and (rewards != self.first_reward).any())

    def _learn(self, buf: _Buffer, adv, ret, update: int, step: int) -> dict:
        cfg, task = self.cfg, self.task
        dtype = torch.get_default_dtype()
        idx = np.flatnonzero(buf.valid.reshape(-1))
        sums = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0}
        if not len(idx):  # every step of the rollout was a reset (one env, rollout = 1): nothing to learn from
            return sums

        def flat(x):
            return torch.as_tensor(x.reshape(-1, *x.shape[2:])[idx], dtype=dtype)

        obs, b_adv, b_ret = flat(buf.obs), flat(adv), flat(ret)
        b_logp = flat(buf.logp)
        actions = torch.as_tensor(buf.actions.reshape(-1, *buf.actions.shape[2:])[idx])
        if not task.action.discrete:
            actions = actions.to(dtype)
        hist = {k: flat(v) for k, v in buf.hist.items()}
        inputs = task.input_values(obs, torch_ops())
        size = len(idx)
        mb = max(1, size // cfg.minibatches)
        gen = torch.Generator().manual_seed(cfg.seed * 100_003 + update)
        k = (update - 1) * cfg.epochs * cfg.minibatches
        count = 0
        theta, omega = self.model.node_parameters(), self.model.arch_parameters()
        all_params = theta + omega + list(self.critic.parameters())
        steps = self._step_scales(inputs, hist) if cfg.precondition else None
        try:
            for _ in range(cfg.epochs):
                # one minibatch: the whole rollout, in any order; several: a fresh shuffle per epoch
                perm = None if mb >= size else torch.randperm(size, generator=gen)
                for j in range(0, size - mb + 1, mb):
                    b = slice(None) if perm is None else perm[j : j + mb]
                    phase = 2 if cfg.alternate == 0 else (k // cfg.alternate) % 2  # 0: θ, 1: ω, 2: both
                    if cfg.arch_lr == 0:
                        phase = 0
                    if cfg.arch_wait and not self.informed and phase != 0:
                        if phase == 1:  # ω's turn, sat out
                            k += 1
                            continue
                        phase = 0
                    for group, on in ((theta, phase != 1), (omega, phase != 0)):
                        for p in group:
                            p.requires_grad_(on)  # the frozen group's gradients are not even computed
                    value = self.model({name: v[b] for name, v in inputs.items()}, {key: v[b] for key, v in hist.items()})
                    logp, entropy = self.model.log_prob_entropy(value, actions[b])
                    log_ratio = logp - b_logp[b]
                    ratio = log_ratio.exp()
                    a = b_adv[b]
                    a = (a - a.mean()) / (a.std() + 1e-8) if a.numel() > 1 else a
                    pg = torch.max(-a * ratio, -a * ratio.clamp(1 - cfg.clip, 1 + cfg.clip)).mean()
                    ent = entropy.mean()
                    loss = pg - cfg.entropy * ent
                    if not cfg.critic_minibatches:  # the critic has its own optimizer
                        v_loss = 0.5 * ((self._critic(obs[b]).squeeze(-1) - b_ret[b]) ** 2).mean()
                        loss = loss + v_loss
                    if cfg.arch_entropy and phase != 0:
                        loss = loss - cfg.arch_entropy * self.model.arch_entropy()
                    if not torch.isfinite(loss):
                        mb_inputs = {name: v[b] for name, v in inputs.items()}
                        what, node = culprit(self.model, mb_inputs, {key: v[b] for key, v in hist.items()})
                        raise NonFinite(f"the PPO loss is {kinds(loss.detach())} ({what})", step, node)
                    zero_grad(all_params)
                    loss.backward()
                    groups = [] if cfg.critic_minibatches else [(self.opt_critic, list(self.critic.parameters()))]
                    if phase != 1:
                        groups.append((self.opt_theta, theta))
                    if phase != 0:
                        groups.append((self.opt_omega, omega))
                    norms = [clip_grad_norm(params, cfg.grad_clip) for _, params in groups]
                    if not all(torch.isfinite(n) for n in norms):  # before any step: the parameters stay finite
                        what, node = gradient_culprit(self.model)
                        raise NonFinite(what, step, node)
                    before = [p.detach().clone() for p in theta[: len(steps)]] if steps and phase != 1 else []
                    for opt, _ in groups:
                        adam_step(opt)
                    if before and steps:
                        with torch.no_grad():
                            for p, old, scale in zip(theta, before, steps):
                                p.copy_(torch.addcmul(old, p - old, scale))
                    k += 1
                    with torch.no_grad():
                        sums["policy_loss"] += float(pg)
                        sums["value_loss"] += 0.0 if cfg.critic_minibatches else float(v_loss)
                        sums["entropy"] += float(ent)
                        sums["approx_kl"] += float(((ratio - 1) - log_ratio).mean())
                    count += 1
        finally:
            for p in theta + omega:
                p.requires_grad_(True)
        stats = {key: v / max(count, 1) for key, v in sums.items()}
        if cfg.critic_minibatches:
            stats["value_loss"] = self._fit_critic(obs, b_ret, gen, step)
        return stats

    def _critic(self, obs: torch.Tensor) -> torch.Tensor:
        """The critic's value of raw observations (standardised first with ``normalize``),
        each read row-major as one vector (an image's pixels)."""
        if self.cfg.normalize and self.obs_stats.count:
            mean, std = self.obs_stats.mean_std(0)
            obs = ((obs - mean) / std).clamp(-10.0, 10.0)
        rank = len(self.task.obs_shape)
        return self.critic(obs.flatten(-rank) if rank > 1 else obs)

    def _normalize(self, buf: _Buffer, state: _EnvState) -> None:
        """Update the running statistics with this rollout and rescale its rewards by the
        discounted return's std (SB3's VecNormalize, with its clip at 10)."""
        valid = buf.valid.astype(bool)
        self.obs_stats.update([buf.obs[valid]])
        for t in range(buf.T):
            state.discounted = np.where(buf.valid[t] > 0, state.discounted * self.cfg.gamma + buf.raw_rewards[t], state.discounted)
            self.return_stats.update([state.discounted[valid[t]]])
            state.discounted = np.where(buf.dones[t] > 0, 0.0, state.discounted)
        _, std = self.return_stats.mean_std(0)
        buf.rewards = np.clip(buf.raw_rewards / float(std), -10.0, 10.0) * buf.valid

    def _step_scales(self, inputs: dict, hist: dict) -> list:
        """Per-element step scales of the node parameters: 1 / RMS of the node output's
        gradient with respect to each element, averaged over every state seen so far
        (up to :data:`EFFECT_SAMPLES` a rollout, each sample's own gradient)."""
        model = self.model
        size = _batch_size(inputs)
        take = slice(None) if size <= EFFECT_SAMPLES else torch.arange(0, size, size // EFFECT_SAMPLES)[:EFFECT_SAMPLES]
        ins = {k: v[take] for k, v in inputs.items()}
        his = {k: v[take] for k, v in hist.items()}
        n = _batch_size(ins)
        gen = torch.Generator().manual_seed(int(self.effect.count[0]) + 1)
        squares = []
        for g in range(len(model.site_groups)):
            group = model.theta_group(g)
            if not len(group):  # a node without parameters: nothing to scale
                continue
            expanded = {
                name: p.detach().reshape(p.shape[0], 1, *p.shape[1:]).expand(p.shape[0], n, *p.shape[1:]).clone().requires_grad_(True)
                for name, p in group.items()
            }
            value = model.site_value(g, ins, his, expanded)
            value = value.expand(value.shape[0], n, *value.shape[2:])
            signs = (
                torch.randint(0, 2, value.shape, generator=gen, dtype=value.dtype) * 2 - 1 if value.dim() > 2 else torch.ones_like(value)
            )
            grads = torch.autograd.grad((value * signs).sum(), list(expanded.values()), allow_unused=True)
            squares += [torch.zeros_like(p) if gr is None else (gr**2).mean(1) for p, gr in zip(group.values(), grads)]
        self.effect.update_means(squares, n)
        return [1.0 / m.clamp_min(MIN_EFFECT**2).sqrt() for m in self.effect.mean]

    def _fit_critic(self, obs, returns, gen, step: int) -> float:
        """``epochs`` passes over the rollout, ``critic_minibatches`` shuffled minibatches
        each; returns the mean loss."""
        cfg, size = self.cfg, len(obs)
        mb = max(1, size // cfg.critic_minibatches)
        params = list(self.critic.parameters())
        total, count = 0.0, 0
        for _ in range(cfg.epochs):
            perm = torch.randperm(size, generator=gen)
            for j in range(0, size - mb + 1, mb):
                b = perm[j : j + mb]
                loss = 0.5 * ((self._critic(obs[b]).squeeze(-1) - returns[b]) ** 2).mean()
                zero_grad(params)
                loss.backward()
                if not torch.isfinite(clip_grad_norm(params, cfg.grad_clip)):
                    raise NonFinite(
                        f"the critic's loss or gradient is {kinds(loss.detach())} (returns up to {float(returns.abs().max()):.3g})", step
                    )
                adam_step(self.opt_critic)
                total, count = total + float(loss.detach()), count + 1
        return total / max(count, 1)


EFFECT_SAMPLES = 256  # states per rollout for measuring the parameters' effect
MIN_EFFECT = 0.01  # an element whose effect is below this steps as if it were this (at most 100× the learning rate)


class Moments:
    """Running elementwise mean and variance of several arrays (Chan et al.'s parallel
    update), as tensors: what ``normalize`` and ``precondition`` keep between updates."""

    def __init__(self, mean: list, var: list, count: torch.Tensor):
        self.mean, self.var, self.count = mean, var, count

    @classmethod
    def of(cls, shapes: list) -> Moments:
        dtype = torch.get_default_dtype()
        return cls(
            [torch.zeros(s, dtype=dtype) for s in shapes], [torch.ones(s, dtype=dtype) for s in shapes], torch.zeros(1, dtype=torch.float64)
        )

    def update(self, batches: list) -> None:
        """Fold in samples: ``batches[i]`` is [n, *shape_i] (numpy or torch)."""
        n = len(batches[0])
        if n == 0:
            return
        total = float(self.count[0]) + n
        for i, x in enumerate(batches):
            x = torch.as_tensor(np.asarray(x), dtype=self.mean[i].dtype)
            mean, var = x.mean(0), x.var(0, unbiased=False)
            delta = mean - self.mean[i]
            m2 = self.var[i] * float(self.count[0]) + var * n + delta**2 * float(self.count[0]) * n / total
            self.mean[i] = self.mean[i] + delta * n / total
            self.var[i] = m2 / total
        self.count[0] = total

    def update_means(self, means: list, n: int) -> None:
        """Fold in ``n`` samples given only their means (the variance is not kept)."""
        total = float(self.count[0]) + n
        self.mean = [m + (x.detach() - m) * n / total for m, x in zip(self.mean, means)]
        self.count[0] = total

    def mean_std(self, i: int) -> tuple:
        return self.mean[i], (self.var[i] + 1e-8).sqrt()

    def state_dict(self) -> dict:
        return {"mean": [m.clone() for m in self.mean], "var": [v.clone() for v in self.var], "count": self.count.clone()}

    def load_state_dict(self, saved: dict) -> None:
        self.mean, self.var, self.count = [m.clone() for m in saved["mean"]], [v.clone() for v in saved["var"]], saved["count"].clone()


EPISODE_LIMIT = 1000  # a coloured noise sequence's length where the env declares no step limit


def episode_limit(envs) -> int:
    """The env's episode step limit (gymnasium's TimeLimit), else :data:`EPISODE_LIMIT`."""
    spec = envs.envs[0].spec
    limit = spec.max_episode_steps if spec is not None else None
    return int(limit) if limit else EPISODE_LIMIT


class _EnvState:
    """Where the vector env is between rollouts, and what replays it: how each env's
    current episode began and the actions it has taken since."""

    def __init__(self, obs, n: int, seed: int, episode_limit: int):
        self.obs = obs
        self.autoreset = np.zeros(n, dtype=bool)  # the next step only resets (NEXT_STEP)
        self.first = np.ones(n, dtype=bool)  # obs is an episode's first observation
        self.ep_return = np.zeros(n)
        self.steps = 0  # valid environment steps so far
        self.noise: torch.Tensor | None = None  # the correlated exploration noise, per env (coloured: its sequences)
        self.noise_position = np.zeros(n, dtype=np.int64)  # each env's step in its coloured sequence
        self.episode_limit = episode_limit  # a coloured sequence's length: the env's step limit
        self.discounted = np.zeros(n)  # each env's discounted return so far (normalize's reward scale)
        self.began: list = [{"seed": seed + i} for i in range(n)]  # each episode's reset: a seed, or the generator's state
        self.episode: list = [[] for _ in range(n)]  # each env's actions since its episode began

    def record(self, envs, env_action) -> None:
        """Before a vector step: an env it resets begins an episode from its generator's
        state now; the others take their actions."""
        env_action = np.array(env_action, copy=True)
        for i, resets in enumerate(self.autoreset):
            if resets:
                self.began[i] = {"rng": envs.envs[i].np_random.bit_generator.state}
                self.episode[i] = []
            else:
                self.episode[i].append(env_action[i])

    def snapshot(self) -> dict:
        return {
            "obs": torch.from_numpy(np.array(self.obs)),
            "autoreset": torch.from_numpy(self.autoreset.copy()),
            "first": torch.from_numpy(self.first.copy()),
            "ep_return": torch.from_numpy(self.ep_return.copy()),
            "steps": self.steps,
            "noise": self.noise,
            "noise_position": torch.from_numpy(self.noise_position.copy()),
            "discounted": torch.from_numpy(self.discounted.copy()),
            "began": list(self.began),
            "episode": [torch.from_numpy(np.array(actions)) if actions else None for actions in self.episode],
        }

    @classmethod
    def restore(cls, envs, saved: dict, seed: int, task) -> _EnvState:
        """Each env reset as its episode began and stepped through the actions since;
        its observation must be the one saved, or the environment is not deterministic."""
        envs.reset(seed=seed)
        obs = saved["obs"].numpy().copy()  # the runtime sees every observation as one array (dicts flattened)
        state = cls(obs, envs.num_envs, seed, episode_limit(envs))
        for i, env in enumerate(envs.envs):
            began = state.began[i] = saved["began"][i]
            if "rng" in began:
                env.np_random.bit_generator.state = began["rng"]
                now, _ = env.reset()
            else:
                now, _ = env.reset(seed=began["seed"])
            actions = [] if saved["episode"][i] is None else list(saved["episode"][i].numpy())
            for action in actions:
                now, *_ = env.step(action)
            state.episode[i] = actions
            if not np.array_equal(now, obs[i]):
                raise CheckpointError(
                    f"{task.env_id} did not come back to its saved state when replayed, so this run cannot be resumed: "
                    "its resets and steps are not determined by its seed and actions alone"
                )
        state.autoreset = saved["autoreset"].numpy().copy()
        envs._autoreset_envs = state.autoreset.copy()  # SyncVectorEnv's NEXT_STEP flags: these envs reset on their next step
        state.first = saved["first"].numpy().copy()
        state.ep_return = saved["ep_return"].numpy().copy()
        state.steps, state.noise = saved["steps"], saved["noise"]
        state.noise_position = saved["noise_position"].numpy().copy()
        state.discounted = saved["discounted"].numpy().copy()
        return state


@dataclass
class Rollouts:
    """The states of consecutive rollouts, in order: ``obs`` [T, N, *obs_shape], ``first``
    and ``valid`` [T, N] (an episode's first step; a real step, not a reset), and the
    graph's history features ``hist`` {(site, slot): [T, N, ...]}."""

    obs: np.ndarray
    first: np.ndarray
    valid: np.ndarray
    hist: dict

    @property
    def states(self) -> int:
        return int(self.valid.sum())

    @classmethod
    def joined(cls, parts: list) -> Rollouts:
        return cls(
            np.concatenate([r.obs for r in parts]),
            np.concatenate([r.first for r in parts]),
            np.concatenate([r.valid for r in parts]),
            {k: np.concatenate([r.hist[k] for r in parts]) for k in parts[0].hist},
        )

    def state_dict(self) -> dict:
        """As tensors (a checkpoint holds it); history keys (site, slot) as a list."""
        t = torch.from_numpy
        return {"obs": t(self.obs), "first": t(self.first), "valid": t(self.valid), "hist": [(k, t(v)) for k, v in self.hist.items()]}

    @classmethod
    def of(cls, saved: dict) -> Rollouts:
        return cls(saved["obs"].numpy(), saved["first"].numpy(), saved["valid"].numpy(), {tuple(k): v.numpy() for k, v in saved["hist"]})


class _Buffer:
    """One rollout [T, N]: observations, history features, actions and what PPO needs."""

    def __init__(self, T: int, n: int, task):
        act_shape = () if task.action.discrete else (task.action.n,)
        self.obs = np.zeros((T, n, *task.obs_shape))
        self.actions = np.zeros((T, n, *act_shape), dtype=np.int64 if task.action.discrete else np.float64)
        self.logp, self.values, self.rewards = np.zeros((T, n)), np.zeros((T, n)), np.zeros((T, n))
        self.raw_rewards = np.zeros((T, n))  # the environment's rewards (``rewards`` may be rescaled)
        self.terminated, self.dones, self.valid = np.zeros((T, n)), np.zeros((T, n)), np.zeros((T, n))
        self.first = np.zeros((T, n), dtype=bool)  # an episode's first step (history features restart there)
        self.hist: dict = {}
        self.T, self.n = T, n

    def put(self, t, obs, hist, action, logp, value, reward, terminated, done, valid):
        self.obs[t], self.actions[t], self.logp[t], self.values[t] = obs, action, logp, value
        self.rewards[t], self.terminated[t], self.dones[t], self.valid[t] = reward, terminated, done, valid
        for key, v in hist.items():
            if key not in self.hist:
                self.hist[key] = np.zeros((self.T, *np.shape(v)))
            self.hist[key][t] = v
