"""CartPole-v1: btc's architecture search (``btc synth examples/cartpole.bt``) beside
stable-baselines3 PPO with rl-baselines3-zoo's CartPole hyperparameters, on the same
machine in the same run.

For each method and seed, two times to 475, both on the training clock (set-up and the
evaluations below excluded):
- to a policy at 475: every 1/100 of the budget the clock stops and the policy the method
  would deliver then is scored over 50 episodes (episode i from ``reset(seed=10_000 + i)``,
  the same for both) — btc's greedy tree of the search's parameters as they are (the
  ``anytime`` snapshot of ``btc.synthesize``), ticked by the interpreter, and SB3's
  deterministic (argmax) MLP policy; the time is that of the first evaluation at 475;
- to a training mean of 475: when the mean return of the last 100 training episodes
  (each trainer's stochastic policy, after every update) first reaches it.
Beside them the wall time of the whole 100k-step run (evaluations excluded) and the final
policy's score over 100 episodes (episode i from ``reset(seed=i)``, as ``btc eval``
scores).

    pip install -e '.[baselines]'
    python benchmarks/cartpole_vs_sb3.py --out benchmarks/results/cartpole_vs_sb3.json   # seeds 0 1 2, ~15 minutes
    python benchmarks/cartpole_vs_sb3.py --seeds 0 --steps 100000
    python benchmarks/cartpole_vs_sb3.py --render benchmarks/results/cartpole_vs_sb3.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import time
from collections.abc import Callable
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import classic_control as cc  # benchmarks/classic_control.py: its batched scoring of SB3's deterministic policy
import numpy as np
import torch
from _machine import cpu  # benchmarks/_machine.py

ROOT = Path(__file__).resolve().parent.parent
TARGET = 475.0
CHECKS = 100  # evaluations of the deliverable policy over the budget (--checks)
CHECK_EPISODES = 50
CHECK_SEED = 10_000
# Both are measured over their last 100 finished training episodes: btc's progress rows
# list the returns of the episodes that ended in each update (row["finished"]).
WINDOW = 100


def window_mean(returns: list) -> float:
    return float(np.mean(returns[-WINDOW:])) if returns else float("nan")


class Checks:
    """The evaluations of a learner's deliverable policy every ``steps / checks`` steps,
    their time kept off the training clock, and when one first scored 475."""

    def __init__(self, steps: int, checks: int):
        self.every, self.next, self.paused = steps // checks, steps // checks, 0.0
        self.hit: tuple | None = None  # (training seconds, steps)
        self.scores: list = []  # (steps, mean) of every evaluation

    def due(self, step: int) -> bool:
        return step >= self.next

    def record(self, seconds: float, step: int, score: Callable[[], float]) -> None:
        """Score the policy now (``score()``, off the clock); ``seconds`` is the clock's
        reading before it."""
        start = time.perf_counter()
        mean = score()
        self.paused += time.perf_counter() - start
        self.scores.append((step, mean))
        if self.hit is None and mean >= TARGET:
            self.hit = (seconds, step)
        while self.next <= step:
            self.next += self.every


def run_btc(seed: int, steps: int, n_checks: int) -> dict:
    """Architecture search alone (``finetune=0, polish=0``), then the greedy tree, scored
    over 100 episodes.  The search's progress rows give the returns of the episodes that
    ended in each update and the seconds since it started; its ``anytime`` snapshots,
    the greedy tree of its parameters as they are."""
    import btc

    program = btc.load(ROOT / "examples" / "cartpole.bt")
    checks = Checks(steps, n_checks)
    hit: list = []
    returns: list = []
    last: dict = {}

    def anytime(stage: str, row: dict, snapshot) -> None:
        if stage != "search":
            return
        seconds = row["seconds"] - checks.paused
        last.update(row, seconds=seconds)
        returns.extend(row["finished"])
        if not hit and returns and window_mean(returns) >= TARGET:
            hit.append((seconds, row["step"]))
        if checks.due(row["step"]):
            checks.record(seconds, row["step"], lambda: btc.evaluate(snapshot(), episodes=CHECK_EPISODES, seed=CHECK_SEED).mean)

    result = btc.synthesize(
        program,
        seed=seed,
        search=steps,
        finetune=0,
        polish=0,
        extract=btc.Extract("greedy"),
        eval_episodes=100,
        anytime=anytime,
    )
    hit_s, hit_steps = hit[0] if hit else (None, None)
    wall = last.get("seconds", result.run.search.seconds)
    return {
        "hit_s": hit_s,
        "hit_steps": hit_steps,
        "policy_s": checks.hit[0] if checks.hit else None,
        "policy_steps": checks.hit[1] if checks.hit else None,
        "checks": checks.scores,
        "wall_s": wall,
        "steps": result.run.search.env_steps,
        "score": result.score.mean,
    }


def run_sb3(seed: int, steps: int, n_checks: int) -> dict:
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    def score(model, episodes: int, first: int) -> float:
        return float(np.mean(cc.score_baseline(cc.deterministic_policy(model), "CartPole-v1", episodes, seed=first)))

    checks = Checks(steps, n_checks)

    class Watch(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start, self.hit, self.hit_steps = time.perf_counter(), None, None

        def seconds(self) -> float:
            return time.perf_counter() - self.start - checks.paused

        def _on_step(self) -> bool:
            if checks.due(self.model.num_timesteps):
                checks.record(self.seconds(), self.model.num_timesteps, lambda: score(self.model, CHECK_EPISODES, CHECK_SEED))
            return True

        def _on_rollout_end(self) -> None:
            returns = [e["r"] for e in self.model.ep_info_buffer]
            if self.hit is None and len(returns) >= 1 and window_mean(returns) >= TARGET:
                self.hit, self.hit_steps = self.seconds(), self.model.num_timesteps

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
    wall = watch.seconds()
    env.close()
    return {
        "hit_s": watch.hit,
        "hit_steps": watch.hit_steps,
        "policy_s": checks.hit[0] if checks.hit else None,
        "policy_steps": checks.hit[1] if checks.hit else None,
        "checks": checks.scores,
        "wall_s": wall,
        "steps": model.num_timesteps,
        "score": score(model, 100, 0),
    }


def fmt(v, spec):
    return "—" if v is None else format(v, spec)


def seconds(v) -> str:
    return "—" if v is None else f"{v:.1f} s"


def render(data: dict) -> str:
    """The README's table and its summary lines."""
    rows = data["rows"]
    lines = [
        f"CartPole-v1, {data['steps']:,} steps; {data['machine']}, {data['threads']} torch thread(s), {data['date']}"
        " (`python benchmarks/cartpole_vs_sb3.py`)",
        "",
        f"| method | seed | time to a policy at {TARGET:g} ({CHECK_EPISODES} episodes, every {data['steps'] // data.get('checks', 20):,} steps) | steps then"
        f" | time to a training mean of {TARGET:g} (last {WINDOW} episodes) | steps then | whole run | final score (100 episodes) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        name = "btc synth (greedy tree)" if r["method"] == "btc" else "SB3 PPO (rl-zoo)"
        lines.append(
            f"| {name} | {r['seed']} | {seconds(r['policy_s'])} | {fmt(r['policy_steps'], ',')} | {seconds(r['hit_s'])}"
            f" | {fmt(r['hit_steps'], ',')} | {r['wall_s']:.1f} s | {r['score']:.1f} |"
        )
    lines.append("")
    means = {}
    for method in ("btc", "sb3"):
        mine = [r for r in rows if r["method"] == method]
        if not mine:
            continue
        means[method] = {key: mean_of(mine, key) for key in ("policy_s", "hit_s", "wall_s")}
        reached = {key: sum(r[key] is not None for r in mine) for key in ("policy_s", "hit_s")}
        m = means[method]
        lines.append(
            f"{method}: to a policy at {TARGET:g} {seconds(m['policy_s'])} ({reached['policy_s']}/{len(mine)} seeds),"
            f" to a training mean of {TARGET:g} {seconds(m['hit_s'])} ({reached['hit_s']}/{len(mine)} seeds),"
            f" whole run {m['wall_s']:.1f} s  "
        )
    if len(means) == 2:
        ratio = {k: None if None in (means["btc"][k], means["sb3"][k]) else means["btc"][k] / means["sb3"][k] for k in means["btc"]}
        lines.append(
            f"btc ÷ SB3: to a policy at {TARGET:g} {fmt(ratio['policy_s'], '.2f')}, to a training mean of {TARGET:g}"
            f" {fmt(ratio['hit_s'], '.2f')}, whole run {fmt(ratio['wall_s'], '.2f')} (means over the seeds that reached it)"
        )
    return "\n".join(lines) + "\n"


def mean_of(rows: list, key: str) -> float | None:
    values = [r[key] for r in rows if r[key] is not None]
    return float(np.mean(values)) if values else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--methods", default="btc,sb3")
    ap.add_argument("--checks", type=int, default=CHECKS, help="evaluations of each learner's deliverable policy over the budget")
    ap.add_argument("--out", type=Path, help="write the results here (JSON)")
    ap.add_argument("--render", type=Path, help="print the table of a results file and stop")
    args = ap.parse_args()
    if args.render:
        print(render(json.loads(args.render.read_text())), end="")
        return
    runners = {"btc": run_btc, "sb3": run_sb3}
    rows = []
    for method in args.methods.split(","):
        for seed in args.seeds:
            r = runners[method](seed, args.steps, args.checks)
            rows.append({"method": method, "seed": seed, **r})
            print(f"# {method} seed {seed}: {r}", flush=True)
    data = {
        "machine": cpu(),
        "threads": torch.get_num_threads(),
        "date": str(datetime.date.today()),
        "steps": args.steps,
        "checks": args.checks,
        "rows": rows,
    }
    if args.out:
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    print()
    print(render(data), end="")


if __name__ == "__main__":
    main()
