"""CartPole-v1: btc's architecture search (``btc synth examples/cartpole.bt``) beside
stable-baselines3 PPO with rl-baselines3-zoo's CartPole hyperparameters, on the same
machine in the same run.

For each method and seed: the wall time until the mean return of the last 16 training
episodes first reaches 475 (both measured the same way, from the episodes each trainer
finished, after every update; 16 is the window of the mean return btc's search reports),
the wall time of the whole 100k-step run, and the final policy's score over 100
evaluation episodes (episode i from ``reset(seed=i)``, as ``btc eval`` scores): the greedy
tree ticked by the interpreter for btc, the deterministic (argmax) MLP policy for SB3.

    pip install -e '.[baselines]'
    python benchmarks/cartpole_vs_sb3.py                  # seeds 0 1 2, about 5 minutes on 2 cores
    python benchmarks/cartpole_vs_sb3.py --seeds 0 --steps 100000
"""

from __future__ import annotations

import argparse
import datetime
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
import torch
from _machine import cpu  # benchmarks/_machine.py

ROOT = Path(__file__).resolve().parent.parent
TARGET = 475.0
# Both are measured over their last 100 finished training episodes: btc's progress rows
# list the returns of the episodes that ended in each update (row["finished"]).
WINDOW = 100


def window_mean(returns: list) -> float:
    return float(np.mean(returns[-WINDOW:])) if returns else float("nan")


def run_btc(seed: int, steps: int) -> dict:
    """Architecture search alone (``finetune=0, polish=0``), then the greedy tree, scored
    over 100 episodes.  The search's progress rows give the returns of the episodes that
    ended in each update and the seconds since it started."""
    import btc

    program = btc.load(ROOT / "examples" / "cartpole.bt")
    hit: list = []
    returns: list = []
    last: dict = {}

    def progress(stage: str, row: dict) -> None:
        if stage != "search":
            return
        last.update(row)
        returns.extend(row["finished"])
        if not hit and returns and window_mean(returns) >= TARGET:
            hit.append((row["seconds"], row["step"]))

    result = btc.synthesize(
        program,
        seed=seed,
        search=steps,
        finetune=0,
        polish=0,
        extract=btc.Extract("greedy"),
        eval_episodes=100,
        progress=progress,
    )
    hit_s, hit_steps = hit[0] if hit else (None, None)
    wall = last.get("seconds", result.run.search.seconds)
    return {"hit_s": hit_s, "hit_steps": hit_steps, "wall_s": wall, "steps": result.run.search.env_steps, "score": result.score.mean}


def run_sb3(seed: int, steps: int) -> dict:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    class Watch(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start, self.hit, self.hit_steps = time.perf_counter(), None, None

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            returns = [e["r"] for e in self.model.ep_info_buffer]
            if self.hit is None and len(returns) >= 1 and window_mean(returns) >= TARGET:
                self.hit, self.hit_steps = time.perf_counter() - self.start, self.model.num_timesteps

    def linear(v):
        return lambda frac: frac * v

    torch.set_num_threads(1)
    env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=32,
        batch_size=256,
        gae_lambda=0.8,
        gamma=0.98,
        n_epochs=20,
        ent_coef=0.0,
        learning_rate=linear(0.001),
        clip_range=linear(0.2),
        seed=seed,
        device="cpu",
        verbose=0,
    )
    watch = Watch()
    model.learn(total_timesteps=steps, callback=watch)
    wall = time.perf_counter() - watch.start
    env.close()
    eval_env = gym.make("CartPole-v1")
    returns = []
    for i in range(100):
        obs, _ = eval_env.reset(seed=i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, _ = eval_env.step(int(action))
            total += float(r)
            done = term or trunc
        returns.append(total)
    eval_env.close()
    return {
        "hit_s": watch.hit,
        "hit_steps": watch.hit_steps,
        "wall_s": wall,
        "steps": model.num_timesteps,
        "score": float(np.mean(returns)),
    }


def fmt(v, spec):
    return "—" if v is None else format(v, spec)


def machine() -> str:
    return cpu()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--methods", default="btc,sb3")
    args = ap.parse_args()
    runners = {"btc": run_btc, "sb3": run_sb3}
    rows = []
    for method in args.methods.split(","):
        for seed in args.seeds:
            r = runners[method](seed, args.steps)
            rows.append((method, seed, r))
            print(f"# {method} seed {seed}: {r}", flush=True)
    print(f"\nCartPole-v1, {args.steps:,} steps; {machine()}, {torch.get_num_threads()} torch thread(s), {datetime.date.today()}\n")
    print(
        f"| method | seed | time to mean return ≥ {TARGET:g} (last {WINDOW} episodes) | steps then | wall, whole run | final score (100 episodes) |"
    )
    print("|---|---|---|---|---|---|")
    for method, seed, r in rows:
        name = "btc synth (greedy tree)" if method == "btc" else "SB3 PPO (rl-zoo)"
        print(f"| {name} | {seed} | {fmt(r['hit_s'], '.1f')} s | {fmt(r['hit_steps'], ',')} | {r['wall_s']:.1f} s | {r['score']:.1f} |")
    for method in ("btc", "sb3"):
        hits = [r["hit_s"] for m, _, r in rows if m == method and r["hit_s"] is not None]
        walls = [r["wall_s"] for m, _, r in rows if m == method]
        if walls:
            print(
                f"\n{method}: mean time to {TARGET:g}: {fmt(np.mean(hits) if hits else None, '.1f')} s "
                f"({len(hits)}/{len(walls)} seeds reached it), mean wall {np.mean(walls):.1f} s"
            )
    btc_w = [r["wall_s"] for m, _, r in rows if m == "btc"]
    sb3_w = [r["wall_s"] for m, _, r in rows if m == "sb3"]
    if btc_w and sb3_w:
        print(f"wall-time ratio btc / SB3: {np.mean(btc_w) / np.mean(sb3_w):.2f}")


if __name__ == "__main__":
    main()
