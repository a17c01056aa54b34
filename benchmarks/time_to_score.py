"""Time to the paper's score: how long btc and stable-baselines3 PPO (rl-baselines3-zoo's
hyperparameters) train, in the same run on the same machine, before each delivers a policy
that scores the paper's figure for btc's method (Table 2) on Acrobot, MountainCar,
MountainCarContinuous and Pendulum (CartPole's time to 475 is benchmarks/cartpole_vs_sb3.py's).

Each learner's deliverable policy is scored over the final evaluation's first 50 episodes
every 1/20 of its budget, the clock stopped meanwhile, and its time to the score is that
of the first evaluation at it ("never" if none):
- btc: the example's pipeline at its file's budget, and the tree the running stage would
  hand on (``btc.synthesize``'s ``anytime`` snapshot: the search's extraction on its
  parameters as they are, fine-tuning's tree, polishing's best candidate), the stages'
  steps added up; the final tree, scored over 100 episodes, is the last evaluation;
- PPO: its deterministic policy.
Beside these, when the mean return of each learner's last 100 training episodes first
reached the score: PPO's stochastic policy; btc's search and fine-tuning episodes (the
soft, stochastic policy), then polishing's candidate trees' episodes (MountainCar's soft
policy never reaches the flag: its trees reach the score in polishing).

Time is wall clock from the start of training, set-up included.  Both learners run on one
torch thread, one after the other; the machine's load weighs on both alike only when
nothing else runs.  Budgets are classic_control.py's BENCHES, final scores its episodes.

    pip install -e '.[baselines]'
    python benchmarks/time_to_score.py --out benchmarks/results/time_to_score.json   # ~25 min a seed
    python benchmarks/time_to_score.py --methods btc --out /tmp/btc.json &   # or each method on a core of its own
    python benchmarks/time_to_score.py --methods ppo --out /tmp/ppo.json
    python benchmarks/time_to_score.py --merge /tmp/btc.json --merge /tmp/ppo.json --out benchmarks/results/time_to_score.json
    python benchmarks/time_to_score.py --render benchmarks/results/time_to_score.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import classic_control as cc  # benchmarks/classic_control.py: the tasks, budgets and rl-zoo's settings
import numpy as np
import torch
from _machine import cpu  # benchmarks/_machine.py
from _results import task_method_seed, with_rows  # benchmarks/_results.py

import btc

WINDOW = 100
EPISODES = 100  # the final score's episodes (seeds EVAL_SEED + i, as classic_control.py scores)
EVALUATIONS = 20  # each learner's deliverable policy is scored this many times over its budget
EVALUATION_EPISODES = 50
TASKS = ("Acrobot-v1", "MountainCar-v0", "MountainCarContinuous-v0", "Pendulum-v1")


class Clock:
    """Wall seconds since ``start`` (less the evaluations' time, :meth:`paused`) and when
    the mean return of the last 100 training episodes first reached ``target``."""

    def __init__(self, target: float):
        self.target, self.start = target, time.perf_counter()
        self.paused_s = 0.0  # the evaluations' time, off the clock
        self.returns: list = []
        self.hit: tuple | None = None  # (seconds, steps, stage)

    def now(self) -> float:
        return time.perf_counter() - self.start

    def paused(self, seconds: float) -> None:
        self.start += seconds
        self.paused_s += seconds

    def episodes(self, returns, steps: int, stage: str) -> None:
        self.returns.extend(returns)
        if self.hit is None and len(self.returns) >= WINDOW and float(np.mean(self.returns[-WINDOW:])) >= self.target:
            self.hit = (self.now(), steps, stage)


def run_btc(bench: cc.Bench, seed: int) -> dict:
    """The example's pipeline at its file's budget.  Every 1/20 of that budget (the stages'
    steps added up) the clock stops and the tree the running stage would hand on (the
    ``anytime`` snapshot: the search's extraction, fine-tuning's tree, polishing's best
    candidate) is scored over the final evaluation's first 50 episodes, as PPO's policy
    is: its time to the score is that of the first evaluation at it, or the whole run's
    where only the final tree (100 episodes) scores it."""
    clock = Clock(bench.paper)
    delivered: list = [None, None]
    every = bench.steps // EVALUATIONS
    done = {"search": 0, "finetune": 0, "polish": 0}  # each stage's steps so far
    due = [every]

    def anytime(stage: str, row: dict, snapshot) -> None:
        done[stage] = row.get("step", done[stage])
        steps = sum(done.values())
        clock.episodes(row.get("finished", ()), steps, stage)
        if delivered[0] is None and steps >= due[0]:
            while due[0] <= steps:
                due[0] += every
            at, began = clock.now(), time.perf_counter()
            if btc.evaluate(snapshot(), episodes=EVALUATION_EPISODES, seed=cc.EVAL_SEED).mean >= bench.paper:
                delivered[:] = [at, steps]
            clock.paused(time.perf_counter() - began)

    run, budget = cc.run_ours(bench, seed, None, EPISODES, anytime=anytime)
    wall = run.wall_s - clock.paused_s
    score = float(np.mean(run.returns))
    if delivered[0] is None and score >= bench.paper:
        delivered[:] = [wall, int(run.env_steps)]
    return {**row_of(clock, tuple(delivered), wall, int(run.env_steps), score), "budget": budget}


def run_ppo(bench: cc.Bench, seed: int) -> dict:
    """rl-zoo's PPO (classic_control.py's); every 1/20 of the budget its deterministic
    policy is scored over the final evaluation's first 50 episodes, the clock stopped
    meanwhile: its time to the score is that of the first evaluation at it."""
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    clock = Clock(bench.paper)
    delivered: list = [None, None]
    every = bench.steps // EVALUATIONS

    class Watch(BaseCallback):
        def __init__(self):
            super().__init__()
            self.next = every

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "episode" in info:
                    clock.episodes([info["episode"]["r"]], self.model.num_timesteps, "training")
            if delivered[0] is None and self.model.num_timesteps >= self.next:
                self.next += every
                at, began = clock.now(), time.perf_counter()
                act = cc.deterministic_policy(self.model)
                if np.mean(cc.score_baseline(act, bench.env_id, EVALUATION_EPISODES)) >= bench.paper:
                    delivered[:] = [at, self.model.num_timesteps]
                clock.paused(time.perf_counter() - began)
            return True

    act, steps, _ = cc.train_baseline("ppo", bench, seed, bench.steps, callback=Watch())
    wall = clock.now()
    return row_of(clock, tuple(delivered), wall, steps, float(np.mean(cc.score_baseline(act, bench.env_id, EPISODES))))


def row_of(clock: Clock, delivered: tuple, wall: float, steps: int, score: float) -> dict:
    seconds, at, stage = clock.hit if clock.hit else (None, None, None)
    return {
        "delivered_s": delivered[0],
        "delivered_steps": delivered[1],
        "training_hit_s": seconds,
        "training_hit_steps": at,
        "training_hit_stage": stage,
        "wall_s": wall,
        "steps": int(steps),
        "score": score,
    }


def fmt(v, spec: str) -> str:
    return "—" if v is None else format(v, spec)


def render(data: dict) -> str:
    head = (
        f"Time to the paper's score, {data['machine']}, Python {data['python']}; {data['date']}; "
        f"btc's example pipelines beside SB3 PPO (rl-zoo), one torch thread each; {data.get('how', 'one after the other')} "
        f"(`python benchmarks/time_to_score.py`)."
    )
    out = [
        head,
        "",
        "| task | paper's score | seed | btc: time to its first evaluation at the score (steps) "
        "| PPO: time to its first evaluation at the score (steps) | btc ÷ PPO | btc: last 100 training episodes "
        "at the score | PPO: last 100 training episodes at the score | btc: whole budget (final score) | PPO: whole budget (final score) |",
        "|---|---:|---:|---|---|---:|---|---|---|---|",
    ]
    for task in data["tasks"]:
        for seed in sorted({r["seed"] for r in data["rows"] if r["task"] == task}):
            got = {r["method"]: r for r in data["rows"] if r["task"] == task and r["seed"] == seed}
            b, p = got.get("btc"), got.get("ppo")
            if b is None or p is None:
                continue
            ratio = b["delivered_s"] / p["delivered_s"] if b["delivered_s"] and p["delivered_s"] else None
            out.append(
                f"| {task} | {data['paper'][task]:g} | {seed} | {delivered(b)} | {delivered(p)} | {fmt(ratio, '.2f')} "
                f"| {hit(b)} | {hit(p)} | {b['wall_s']:.1f} s ({b['score']:.2f}) | {p['wall_s']:.1f} s ({p['score']:.2f}) |"
            )
    return "\n".join(out)


def delivered(row: dict) -> str:
    return "never" if row["delivered_s"] is None else f"{row['delivered_s']:.1f} s ({row['delivered_steps']:,})"


def hit(row: dict) -> str:
    if row["training_hit_s"] is None:
        return "never"
    stage = "" if row["training_hit_stage"] == "training" else f", {row['training_hit_stage']}"
    return f"{row['training_hit_s']:.1f} s ({row['training_hit_steps']:,}{stage})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--methods", default="btc,ppo")
    ap.add_argument("--out", help="result file; rows are added to it (same task, method and seed replaced)")
    ap.add_argument("--render", help="print the README table of a result file and exit")
    ap.add_argument("--merge", action="append", default=[], help="add a result file's rows to --out and exit (repeatable)")
    args = ap.parse_args()
    if args.render:
        print(render(json.loads(Path(args.render).read_text())))
        return
    if args.merge:
        if not args.out:
            raise SystemExit("--merge needs --out: the result file the rows go into")
        merged = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {"rows": []}
        for name in args.merge:
            extra = json.loads(Path(name).read_text())
            merged["rows"] = with_rows(merged["rows"], extra["rows"], task_method_seed)
            merged.update({k: v for k, v in extra.items() if k not in ("rows", "tasks", "paper")})
            merged["tasks"] = [t for t in TASKS if t in set(merged.get("tasks", [])) | set(extra["tasks"])]
            merged["paper"] = {**merged.get("paper", {}), **extra["paper"]}
        merged["how"] = "each method in a process of its own, side by side on the 2 cores"
        Path(args.out).write_text(json.dumps(merged, indent=1) + "\n")
        print(render(merged))
        return
    benches = {b.env_id: b for b in cc.BENCHES}
    tasks = args.tasks.split(",")
    unknown = [t for t in tasks if t not in benches]
    if unknown:
        raise SystemExit(f"unknown task(s) {', '.join(unknown)}; the tasks are {', '.join(TASKS)}")
    out = Path(args.out) if args.out else None
    data = json.loads(out.read_text()) if out and out.exists() else {"rows": []}
    data.update(machine=cpu(), python=platform.python_version(), date=str(datetime.date.today()))
    data["tasks"] = [t for t in TASKS if t in set(tasks) | set(data.get("tasks", []))]
    data["paper"] = {t: benches[t].paper for t in data["tasks"]}
    runners = {"btc": run_btc, "ppo": run_ppo}
    for task in tasks:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for method in args.methods.split(","):
                row = {"task": task, "method": method, "seed": seed, **runners[method](benches[task], seed)}
                print(f"# {task} {method} seed {seed}: {row}", flush=True)
                data["rows"] = with_rows(data["rows"], [row], task_method_seed)
                if out:
                    out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


if __name__ == "__main__":
    main()
