"""The PPO trainer (runtime/ppo.py): GAE on a hand-computed case, gymnasium's NEXT_STEP
autoreset (reset steps are no transitions; truncation bootstraps; history restarts), and
determinism under a seed.  Budget: about 15 s."""

import gymnasium as gym
import numpy as np
import torch
from strategies import TASKS

from btc.compiler import load_text, lower
from btc.runtime.train.noise import powerlaw_noise
from btc.runtime.train.ppo import PPOConfig, PPOTrainer, gae, make_envs

CARTPOLE = (
    TASKS["cartpole"]
    + """grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""
)
PENDULUM = (
    TASKS["pendulum"]
    + """grammar {
    BT   := seq(Cond, BT) | Act
    Cond := affine(s)
    Act  := pid(s, goal = [1, 0, 0])
}
synth { depth = 2 }
"""
)


def test_gae_by_hand():
    """Three envs, three steps, γ = λ = 0.5.  Env 0 is truncated at t = 1, env 1
    terminates at t = 1 (t = 2 is their reset step), env 2 runs on."""
    values = np.array([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [3.0, 3.0, 3.0]])
    rewards = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    terminated = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], dtype=float)
    dones = np.array([[0, 0, 0], [1, 1, 0], [0, 0, 0]], dtype=float)
    valid = np.array([[1, 1, 1], [1, 1, 1], [0, 0, 1]], dtype=float)
    next_value = np.array([4.0, 4.0, 4.0])
    adv, ret = gae(rewards, values, next_value, terminated, dones, valid, 0.5, 0.5)
    # env 0: δ1 = 1 + ½·3 − 2 = ½ (bootstraps from V(final obs) = values[2]); δ0 = 1 + ½·2 − 1 = 1, A0 = 1 + ¼·½
    # env 1: δ1 = 1 − 2 = −1 (terminated: no bootstrap); A0 = 1 + ¼·(−1)
    # env 2: δ2 = 1 + ½·4 − 3 = 0; δ1 = 1 + ½·3 − 2 = ½; A0 = 1 + ¼·½
    expected = np.array([[1.125, 0.75, 1.125], [0.5, -1.0, 0.5], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(adv, expected)
    np.testing.assert_allclose(ret, expected + values)


def trainer(text, **overrides):
    prog = load_text(text, "t.bt")
    steps = overrides.pop("steps", None)
    cfg = PPOConfig.of(prog.synth.replace(**overrides), steps=steps)
    return prog, PPOTrainer(lower(prog.grammar, prog.synth.depth), prog.task, cfg)


def test_next_step_autoreset_rows_are_masked_and_replay_exactly():
    prog, tr = trainer(CARTPOLE, envs=2, rollout=120, seed=3)
    envs = make_envs(prog.task, 2)
    state = tr.start(envs)
    buf = tr.collect(envs, state)
    envs.close()
    all_lengths = []
    assert buf.dones.sum() >= 4  # a random policy ends several CartPole episodes in 120 steps
    for i in range(2):
        done_rows = np.flatnonzero(buf.dones[:, i])
        invalid = np.flatnonzero(buf.valid[:, i] == 0)
        assert list(invalid) == [t + 1 for t in done_rows if t + 1 < 120]  # exactly the steps after a done
        assert (buf.rewards[invalid, i] == 0).all() and (buf.dones[invalid, i] == 0).all()
        for t in invalid[invalid + 1 < 120]:
            assert np.abs(buf.obs[t + 1, i]).max() <= 0.05  # the next episode's first observation
        # replay env i's valid actions in a plain env from the same seed: same observations
        env = gym.make("CartPole-v1")
        obs, _ = env.reset(seed=3 + i)
        lengths, length = [], 0
        for t in range(120):
            if not buf.valid[t, i]:
                obs, _ = env.reset()
                continue
            np.testing.assert_allclose(buf.obs[t, i], obs)
            obs, _, term, trunc, _ = env.step(int(buf.actions[t, i]))
            length += 1
            if term or trunc:
                lengths.append(length)
                length = 0
        env.close()
        all_lengths += lengths
    assert state.steps == int(buf.valid.sum())
    assert sorted(tr.returns) == sorted(all_lengths)  # CartPole: an episode's return is its length


def test_truncation_restarts_history_and_bootstraps():
    """Pendulum episodes are truncated at 200 steps: row 200 is the reset step, row 201
    the next episode's first observation, where integral(goal − s) starts again."""
    prog, tr = trainer(PENDULUM, envs=1, rollout=203, seed=0)
    envs = make_envs(prog.task, 1)
    state = tr.start(envs)
    buf = tr.collect(envs, state)
    envs.close()
    assert buf.dones[199, 0] == 1 and buf.terminated[199, 0] == 0 and buf.valid[200, 0] == 0
    goal = np.array([1.0, 0.0, 0.0])
    key = next(k for k in buf.hist if buf.hist[k].shape[-1] == 3 and not np.allclose(buf.hist[k][5], goal - buf.obs[5, 0]))
    integral = buf.hist[key][:, 0]
    np.testing.assert_allclose(integral[201], goal - buf.obs[201, 0])
    np.testing.assert_allclose(integral[200], integral[199] + goal - buf.obs[200, 0])  # still the old episode
    adv, _ = gae(buf.rewards, buf.values, np.zeros(1), buf.terminated, buf.dones, buf.valid, 0.9, 1.0)
    delta = buf.rewards[199, 0] + 0.9 * buf.values[200, 0] - buf.values[199, 0]
    np.testing.assert_allclose(adv[199, 0], delta)  # bootstraps from V(final observation)
    assert adv[200, 0] == 0


def run_tiny(seed):
    prog, tr = trainer(CARTPOLE, envs=2, rollout=16, steps=96, epochs=2, minibatches=2, seed=seed)
    rows = [{k: v for k, v in u.as_dict().items() if k != "seconds"} for u in tr.run()]
    return rows, tr.model.state_dict(), tr.critic.state_dict()


def test_same_seed_same_result():
    a, b, c = run_tiny(7), run_tiny(7), run_tiny(8)
    assert repr(a[0]) == repr(b[0])  # repr: NaN (no episode finished yet) equals itself
    for x, y in ((a[1], b[1]), (a[2], b[2])):
        assert all(torch.equal(x[k], y[k]) for k in x)
    assert not all(torch.equal(a[1][k], c[1][k]) for k in a[1])


def test_a_rollout_of_one_reset_step_learns_nothing_and_stays_finite():
    """Found by a probe: with one environment and ``rollout = 1`` the update after an
    episode's end holds only its reset step, and the preconditioner's running mean of no
    samples was 0/0: the next step made every parameter NaN."""
    prog, tr = trainer(CARTPOLE, envs=1, rollout=1, steps=200, epochs=2, seed=0)
    rows = list(tr.run())
    assert len(rows) == 200 and len(tr.returns) > 0  # some episode ended, and its reset step was an update of its own
    assert all(torch.isfinite(p).all() for p in tr.model.parameters())


def test_alternation_steps_one_group_at_a_time(monkeypatch):
    """With ``alternate`` = 1 the first minibatch step moves θ only, the second ω only."""
    from btc.runtime.train import ppo

    prog, tr = trainer(CARTPOLE, envs=2, rollout=16, steps=32, epochs=1, minibatches=2, alternate=1, anneal=0)
    omega0 = tr.model.omega.detach().clone()
    theta0 = [p.detach().clone() for p in tr.model.node_parameters()]
    seen = []
    original = ppo.adam_step

    def spy(opt):
        if opt is tr.opt_omega:
            seen.append((torch.equal(tr.model.omega, omega0), [torch.equal(p, q) for p, q in zip(tr.model.node_parameters(), theta0)]))
        return original(opt)

    monkeypatch.setattr(ppo, "adam_step", spy)
    list(tr.run())
    assert len(seen) == 1  # ω stepped once, on the second minibatch
    omega_untouched, theta_same = seen[0]
    assert omega_untouched and not all(theta_same)  # θ had moved before ω's first step


MOUNTAINCAR = """task mountaincar {
    env     = gym("MountainCar-v0")
    input x = obs as [position, velocity]
    actions = [push_left, no_push, push_right]
}
""" + CARTPOLE[CARTPOLE.index("grammar") :]


def test_with_arch_wait_omega_waits_until_some_step_tells_actions_apart():
    """MountainCar pays -1 a step wherever a random policy goes, and its episodes end by the
    time limit only: every advantage is the critic's noise.  With ``arch_wait`` ω stays as
    it started while θ steps; without, ω steps on the noise.  CartPole's first fall is
    signal: ω steps in the first update."""
    for wait in (1, 0):
        prog, tr = trainer(MOUNTAINCAR, envs=2, rollout=64, steps=1280, seed=1, arch_wait=wait)
        omega, theta = tr.model.omega.detach().clone(), [p.detach().clone() for p in tr.model.node_parameters()]
        rows = list(tr.run())
        assert rows[-1].episodes == 6 and not tr.informed
        assert torch.equal(omega, tr.model.omega) == bool(wait)
        assert not all(torch.equal(p, q) for p, q in zip(theta, tr.model.node_parameters()))
    prog, tr = trainer(CARTPOLE, envs=2, rollout=32, steps=64, seed=1, arch_wait=1)
    omega = tr.model.omega.detach().clone()
    next(iter(tr.run()))
    assert tr.informed and not torch.equal(omega, tr.model.omega)


def test_the_architecture_entropy_bonus_holds_omega_near_uniform():
    """MountainCar's reward is -1 everywhere a random policy goes: with nothing to learn,
    ω drifts on noise (``arch_wait = 0``: ω steps before any signal); the entropy bonus on ω
    keeps its choice spread out instead."""
    task = """task mountaincar {
    env     = gym("MountainCar-v0")
    input x = obs as [position, velocity]
    actions = [push_left, no_push, push_right]
}
"""
    text = task + CARTPOLE[CARTPOLE.index("grammar") :]
    entropies = []
    for bonus in (0.0, 1.0):
        prog, tr = trainer(text, envs=2, rollout=64, steps=1280, seed=1, arch_entropy=bonus, arch_lr=0.05, arch_wait=0)
        with torch.no_grad():
            tr.model.omega.normal_(0.0, 1.0, generator=torch.Generator().manual_seed(0))
        start = float(tr.model.arch_entropy().detach())
        list(tr.run())
        entropies.append(float(tr.model.arch_entropy().detach()))
    assert entropies[0] < entropies[1] and entropies[1] > start


def exploration_noise(envs: int, rollout: int, **settings) -> tuple:
    """One Pendulum rollout's exploration noise, (action − mean) / std, [T, envs], its buffer
    and the envs' state after it."""
    prog, tr = trainer(PENDULUM, envs=envs, rollout=rollout, seed=0, **settings)
    vector = make_envs(prog.task, envs)
    state = tr.start(vector)
    seen = []
    original = tr.model.sample

    def spy(value, noise=None):
        action, logp = original(value, noise)
        seen.append(((action - value) / tr.model.log_std.exp()).squeeze(-1).numpy().copy())
        return action, logp

    tr.model.sample = spy
    buf = tr.collect(vector, state)
    vector.close()
    return np.array(seen), buf, state


def test_correlated_noise_is_standard_normal_per_step_and_lasts():
    """With ``noise_correlation`` ρ the exploration noise (action − mean) / std is N(0, 1)
    at every step, its lag-1 autocorrelation is ρ within an episode, and it starts afresh
    at each episode's first step (Pendulum's episodes end at step 200; row 200 is the
    reset step, row 201 the next episode's first)."""
    noise, buf, _ = exploration_noise(envs=48, rollout=203, noise_correlation=0.9)
    assert buf.valid[200].sum() == 0 and buf.valid[201].all()
    assert abs(noise.mean()) < 0.05 and abs(noise.std() - 1) < 0.05
    within = np.corrcoef(noise[:199].ravel(), noise[1:200].ravel())[0, 1]
    assert 0.88 < within < 0.92
    across = np.corrcoef(noise[199], noise[201])[0, 1]  # ρ² ≈ 0.81 if the noise carried over
    assert abs(across) < 0.45


def test_pink_noise_is_standard_normal_per_step_mixes_time_scales_and_restarts_each_episode():
    """With ``noise_color`` β = 1 each episode's noise is one pink sequence of the env's
    step limit (Pendulum: 200): N(0, 1) at every step, correlated over many lags — lag 1
    near 0.7, still clearly above 0 at lag 20, where AR(1) noise of ρ = 0.7 has
    forgotten it (0.7^20 ≈ 0.001) — and independent of the episode before."""
    noise, _, state = exploration_noise(envs=64, rollout=203, noise_color=1.0)
    assert state.episode_limit == 200
    assert abs(noise[:200].mean()) < 0.1 and abs(noise[:200].std() - 1) < 0.05
    lag = lambda k: np.corrcoef(noise[: 200 - k].ravel(), noise[k:200].ravel())[0, 1]  # noqa: E731
    assert 0.6 < lag(1) < 0.8 and lag(20) > 0.1
    assert abs(np.corrcoef(noise[199], noise[201])[0, 1]) < 0.35  # a new sequence for the new episode


def test_powerlaw_noise_has_unit_variance_and_its_exponents_spectrum():
    torch.manual_seed(0)
    for beta, lag1 in ((0.0, 0.0), (1.0, 0.77), (2.0, 0.98)):
        for length in (200, 999):
            x = powerlaw_noise(beta, 1000, length, 2, torch.float64)
            assert x.shape == (1000, length, 2)
            assert abs(x.var().item() - 1) < 0.05
            r = (x[:, 1:] * x[:, :-1]).mean().item()
            assert abs(r - lag1) < 0.08, (beta, length, r)


def test_independent_noise_is_the_default():
    noise, _, _ = exploration_noise(envs=2, rollout=300)
    assert abs(np.corrcoef(noise[:-1].ravel(), noise[1:].ravel())[0, 1]) < 0.1


def critic_error(critic_minibatches: int, seed: int) -> float:
    """The critic's mean squared error on a fresh rollout after six PPO updates."""
    prog, tr = trainer(
        PENDULUM,
        envs=4,
        rollout=200,
        steps=6 * 800,
        epochs=5,
        seed=seed,
        gamma=0.9,
        anneal=0,
        critic_minibatches=critic_minibatches,
        normalize=0,  # the critic's error in the returns' own units
    )
    list(tr.run())
    envs = make_envs(prog.task, 4)
    state = tr.start(envs)
    buf = tr.collect(envs, state)
    envs.close()
    with torch.no_grad():
        next_value = tr.critic(torch.as_tensor(state.obs, dtype=torch.get_default_dtype())).squeeze(-1).numpy()
    _, ret = gae(buf.rewards, buf.values, next_value, buf.terminated, buf.dones, buf.valid, 0.9, 0.95)
    valid = buf.valid == 1
    return float(np.mean((buf.values[valid] - ret[valid]) ** 2))


def test_a_critic_fitted_apart_learns_the_returns_faster():
    """``critic_minibatches`` fits the critic on its own, many small steps an update: on
    Pendulum (returns of −100s) its error after a few updates is far below the one the
    critic reaches stepping with the policy's single full-batch minibatch."""
    assert critic_error(16, 0) < 0.5 * critic_error(0, 0)


def test_without_an_architecture_rate_theta_steps_every_minibatch(monkeypatch):
    from btc.runtime.train import ppo

    prog, tr = trainer(CARTPOLE, envs=2, rollout=16, steps=32, epochs=1, minibatches=2, arch_lr=0, anneal=0)
    steps = []
    original = ppo.adam_step
    monkeypatch.setattr(ppo, "adam_step", lambda opt: (opt is tr.opt_theta and steps.append(1)) or original(opt))
    omega0 = tr.model.omega.detach().clone()
    list(tr.run())
    assert len(steps) == 2 and torch.equal(tr.model.omega, omega0)


# ---- precondition and normalize ------------------------------------------------------------


PARAMETER_FREE = (
    """condition leaning(x: vec) { return x[2] }
action right() { return [0, 1] }
action toward(x: vec) { return [-x[2], x[2]] }
"""
    + TASKS["cartpole"]
    + """grammar {
    BT   := fallback(Cond, Act, Act) | Act
    Cond := affine(x) | leaning(x)
    Act  := constant() | right() | toward(x)
}
"""
)


def test_nodes_without_parameters_train_beside_preconditioned_ones():
    """A node with no ``param`` has nothing to precondition: its group is skipped (it
    used to crash the effect measurement), and the other nodes' parameters still step."""
    prog, tr = trainer(PARAMETER_FREE, envs=2, rollout=16, steps=64, precondition=1)
    theta0 = [p.detach().clone() for p in tr.model.node_parameters()]
    assert any(not len(tr.model.theta_group(g)) for g in range(len(tr.model.site_groups)))
    list(tr.run())
    assert not all(torch.equal(p, q) for p, q in zip(tr.model.node_parameters(), theta0))


def test_moments_match_numpy_over_uneven_batches():
    from btc.runtime.train.ppo import Moments

    rng = np.random.default_rng(0)
    parts = [rng.normal(3.0, 2.0, size=(n, 2)) for n in (1, 7, 50, 3)]
    stats = Moments.of([(2,)])
    for x in parts:
        stats.update([x])
    whole = np.concatenate(parts)
    mean, std = stats.mean_std(0)
    assert np.allclose(mean.numpy(), whole.mean(0)) and np.allclose(std.numpy(), whole.std(0), rtol=1e-6)
    assert int(stats.count[0]) == len(whole)


def test_preconditioned_steps_are_one_over_each_weights_input_rms():
    """An affine condition's weight on input i steps by lr / RMS(x_i) (its output's
    gradient is x_i), its bias and a constant action's logits by lr."""
    prog, tr = trainer(CARTPOLE, envs=2, rollout=64, precondition=1)
    envs = make_envs(prog.task, 2)
    buf = tr.collect(envs, tr.start(envs))
    envs.close()
    obs = torch.as_tensor(buf.obs.reshape(-1, 4)[buf.valid.reshape(-1) == 1], dtype=torch.get_default_dtype())
    scales = dict(zip([n for n, _ in tr.model.theta.named_parameters()], tr._step_scales({"x": obs}, {})))
    rms = obs.pow(2).mean(0).sqrt()
    conditions = [n for n in scales if n.endswith(".w")]
    assert conditions
    for name in conditions:
        assert torch.allclose(scales[name], (1 / rms.clamp_min(0.01)).expand_as(scales[name]), rtol=1e-6)
        assert torch.allclose(scales[name.replace(".w", ".b")], torch.ones(()))
    for name in (n for n in scales if n.endswith(".a")):
        assert torch.allclose(scales[name], torch.ones(()), rtol=0.3)  # random signs over the logits: an estimate


def test_a_preconditioned_step_moves_a_small_inputs_weight_further():
    """With precondition, CartPole's weights on its small inputs (cart position and pole
    angle: RMS about 0.05 in the first episodes) move several times further than without,
    against their weights on the velocities (RMS about 0.3–1)."""
    moved = {}
    for pre in (0, 1):
        prog, tr = trainer(CARTPOLE, envs=2, rollout=64, steps=128, epochs=4, anneal=0, precondition=pre, arch_lr=0)
        before = {n: p.detach().clone() for n, p in tr.model.theta.named_parameters() if n.endswith(".w")}
        list(tr.run())
        after = dict(tr.model.theta.named_parameters())
        moved[pre] = torch.stack([(after[n] - w).abs().mean(0) for n, w in before.items()]).mean(0).detach()  # per input
    # without it every weight moves about alike; with it the small inputs' weights move more
    ratio = moved[1] / moved[0]
    assert min(ratio[0], ratio[2]) > 3 * max(ratio[1], ratio[3])


def test_normalized_rewards_leave_the_reported_returns_raw():
    runs = {}
    for norm in (0, 1):
        prog, tr = trainer(PENDULUM, envs=2, rollout=200, steps=800, seed=1, normalize=norm)
        runs[norm] = (list(tr.run()), tr)
    raw, scaled = runs[0][0], runs[1][0]
    assert [u.episodes for u in raw] == [u.episodes for u in scaled]
    first = raw[0].finished + raw[1].finished
    assert first and all(-2000 < r < 0 for r in first)  # Pendulum's returns, not rescaled ones
    tr = runs[1][1]
    steps = scaled[-1].step  # valid steps: the reset rows are none
    assert float(tr.return_stats.count[0]) == steps == float(tr.obs_stats.count[0])
    assert abs(float(tr.obs_stats.mean[0][2])) < 8  # the angular velocity's mean, in rad/s


# ---- non-finite values stop training, naming the step and the node ------------------------

SHAKY = (
    TASKS["cartpole"]
    + """condition shaky(x: vec) {
    param b: real = 0
    return sqrt(x[0] + 0.05) + b
}
condition kink(x: vec) {
    param w: real = 0
    return sqrt(abs(w)) * x[0] - 0.01
}
"""
)


def nonfinite_trainer(cond: str, **overrides):
    grammar = f"grammar {{\n    BT := seq(Cond, BT) | Act\n    Cond := {cond}(x)\n    Act := constant()\n}}\n"
    return trainer(SHAKY + grammar, envs=2, rollout=16, steps=160, **overrides)


def test_a_node_whose_output_goes_nan_stops_training_at_that_node():
    from btc.runtime.train.finite import NonFinite

    _, tr = nonfinite_trainer("shaky")
    try:
        list(tr.run())
    except NonFinite as e:
        assert e.what == "condition 'shaky' gave nan on these states"
        assert e.node.name == "shaky" and (e.node.where.line, e.node.where.col) == (6, 11)
        assert e.step == 24  # carts start within ±0.05: the first steps are finite, until one drifts left of -0.05
    else:
        raise AssertionError("no NonFinite")


def test_a_non_finite_gradient_stops_training_before_any_step():
    from btc.runtime.train.finite import NonFinite

    _, tr = nonfinite_trainer("kink")
    before = {k: v.clone() for k, v in tr.model.state_dict().items()}
    try:
        list(tr.run())
    except NonFinite as e:
        assert e.what == "the gradient of parameter 'w' of condition 'kink' is nan" and e.node.name == "kink"
        assert e.step == 31  # the first update's rollout: 2 envs × 16 steps, one of them a reset step
    else:
        raise AssertionError("no NonFinite")
    after = tr.model.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # no optimizer step was taken
    assert all(torch.isfinite(v).all() for v in after.values())


class NaNAfterTen(gym.Env):
    """An environment whose eleventh step's observation is NaN."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        obs = np.full(2, np.nan if self.t > 10 else 0.0, dtype=np.float32)
        return obs, 1.0, False, self.t >= 50, {}


def test_an_environment_that_returns_nan_stops_training_at_that_step():
    from btc.runtime.train.finite import NonFinite

    gym.register("BtcTestNaNAfterTen-v0", entry_point=NaNAfterTen)
    text = 'task t {\n    env = gym("BtcTestNaNAfterTen-v0")\n    input x = obs\n    actions = [a, b]\n}\n'
    text += "grammar {\n    BT := seq(Cond, BT) | Act\n    Cond := affine(x)\n    Act := constant()\n}\n"
    _, tr = trainer(text, envs=2, rollout=16, steps=160)
    try:
        list(tr.run())
    except NonFinite as e:
        assert e.what == "the environment returned nan in its observation" and e.node is None
        assert e.step == 20  # each env's first ten steps were finite
    else:
        raise AssertionError("no NonFinite")


def test_the_lean_adam_step_and_clipping_are_torchs_bit_for_bit():
    """runtime/train/optim.py performs torch's foreach Adam and clip_grad_norm_ by hand;
    over steps with changing rates, a frozen parameter and one group's grads absent, the
    parameters, optimizer states and norms are identical to torch's own."""
    from torch import nn

    from btc.runtime.train.optim import adam_step, clip_grad_norm, zero_grad

    gen = torch.Generator().manual_seed(0)
    shapes = [(3, 5), (5,), (), (2, 1, 4)]
    ours = [nn.Parameter(torch.randn(s, generator=gen)) for s in shapes]
    theirs = [nn.Parameter(p.detach().clone()) for p in ours]
    opt_ours = torch.optim.Adam(ours, lr=0.01, eps=1e-5, foreach=True)
    opt_theirs = torch.optim.Adam(theirs, lr=0.01, eps=1e-5, foreach=True)
    for step in range(40):
        grads = [torch.randn(s, generator=gen) * (10.0 if step % 7 == 0 else 0.1) for s in shapes]
        frozen = step % 5 == 3  # the second parameter sits this step out
        for opt in (opt_ours, opt_theirs):
            opt.param_groups[0]["lr"] = 0.01 * (1 - step / 40)
        zero_grad(ours)
        opt_theirs.zero_grad(set_to_none=True)
        for params in (ours, theirs):
            for i, (p, g) in enumerate(zip(params, grads)):
                if not (frozen and i == 1):
                    p.grad = g.clone()
        n_ours = clip_grad_norm(ours, 0.5)
        n_theirs = nn.utils.clip_grad_norm_(theirs, 0.5, foreach=True)
        assert torch.equal(n_ours, n_theirs)
        adam_step(opt_ours)
        opt_theirs.step()
        for a, b in zip(ours, theirs):
            assert torch.equal(a, b)
    for a, b in zip(ours, theirs):
        sa, sb = opt_ours.state[a], opt_theirs.state[b]
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) and sa[k].dtype == sb[k].dtype for k in sa)
    assert float(clip_grad_norm([nn.Parameter(torch.zeros(2))], 0.5)) == 0.0  # no gradient at all


def test_the_log_std_steps_at_its_own_rate():
    """θ steps at ``lr``; the Gaussian's log-std at ``log_std_lr`` (0: it stays where it starts)."""
    moved = {}
    for rate in (0.0, 0.001, 0.01):
        _, tr = trainer(PENDULUM, envs=2, rollout=50, steps=2 * 2 * 50, epochs=5, seed=0, log_std_lr=rate, anneal=0)
        start = tr.model.log_std.detach().clone()
        theta = [p.detach().clone() for p in tr.model.node_parameters()[:-1]]
        list(tr.run())
        moved[rate] = float((tr.model.log_std.detach() - start).abs().max())
        assert any(not torch.equal(a, b) for a, b in zip(theta, tr.model.node_parameters()[:-1]))
    # 10 minibatch steps at most, each an Adam step of at most about 3.2 learning rates
    assert moved[0.0] == 0.0 and 0.0 < moved[0.001] <= 10 * 3.2 * 0.001 and moved[0.001] < moved[0.01]
