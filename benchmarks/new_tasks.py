"""The generalisation suite: gymnasium tasks that no example covers, each written with only
a task, the paper's grammar and a step budget (benchmarks/new_tasks/*.bt), synthesized with
btc's default settings beside stable-baselines3 PPO with its default hyperparameters on the
same budget.

For each task and seed it records the hard tree's score (the final tree ticked by the
interpreter, episodes 0 … N−1 from ``reset(seed=i)``), the soft policy's final training
return (the search's last update: a stochastic policy on its own training episodes), each
stage's hard-tree score, and PPO's deterministic score on the same episodes.  The gap
between the soft return and the hard score is what extraction and fine-tuning lose.

    python benchmarks/new_tasks.py --seeds 3 --out benchmarks/results/new_tasks.json
    python benchmarks/new_tasks.py --render benchmarks/results/new_tasks.json          # README's table
    python benchmarks/new_tasks.py --render benchmarks/results/new_tasks.json --every  # docs/generalisation.md's

Needs the ``baselines``, ``mujoco`` and ``box2d`` extras (``pip install -e '.[baselines,mujoco,box2d]'``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py
from _results import machine_of, with_rows  # benchmarks/_results.py
from _settings import setting  # benchmarks/_settings.py

import btc

ROOT = Path(__file__).resolve().parent.parent
TASKS = ROOT / "benchmarks" / "new_tasks"
EPISODES = 100


def task_files(names: list | None) -> list:
    files = sorted(TASKS.glob("*.bt"))
    if names:
        files = [f for f in files if f.stem in names]
        missing = set(names) - {f.stem for f in files}
        if missing:
            sys.exit(
                f"unknown task(s): {', '.join(sorted(missing))}; the suite has {', '.join(f.stem for f in sorted(TASKS.glob('*.bt')))}"
            )
    return files


def kind_of(program) -> str:
    return "discrete" if program.make_env().action_space.__class__.__name__ == "Discrete" else "continuous"


def run_ours(path: Path, seed: int, episodes: int, settings: dict | None = None) -> dict:
    program = btc.load(path)
    settings = settings or {}
    result = btc.synthesize(program, seed=seed, eval_episodes=episodes, **settings)
    stages = {s.stage: (s.soft if s.soft is not None else s.hard.mean if s.hard is not None else None) for s in result.stages}
    return dict(
        task=path.stem,
        method="ours" + "".join(f", {k} = {v}" for k, v in sorted(settings.items())),
        seed=seed,
        machine=cpu(),
        budget=result.config.total_steps,
        env_steps=result.env_steps,
        mean=result.score.mean,
        std=result.score.std,
        episodes=result.score.episodes,
        soft=stages.get("search"),
        stages=stages,
        notes=[s.line() for s in result.stages],
        train_s=round(result.seconds, 2),  # the final evaluation included
        nodes=result.tree.n_nodes,
        params=result.tree.n_params,
        returns=[round(float(r), 4) for r in result.score.returns],
    )


def run_ppo(path: Path, seed: int, episodes: int, settings: dict | None = None) -> dict:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    program = btc.load(path)
    budget = program.synth.total_steps
    env = make_vec_env(lambda: program.make_env(), n_envs=1, seed=seed)
    start = time.perf_counter()
    model = PPO("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    model.learn(total_timesteps=budget)
    wall = time.perf_counter() - start
    returns = []
    one = program.make_env()
    for i in range(episodes):
        obs, _ = one.reset(seed=i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = one.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return dict(
        task=path.stem,
        method="ppo",
        seed=seed,
        machine=cpu(),
        budget=budget,
        env_steps=int(model.num_timesteps),
        mean=float(np.mean(returns)),
        std=float(np.std(returns)),
        episodes=episodes,
        train_s=round(wall, 2),
        returns=[round(r, 4) for r in returns],
    )


def pooled(rows: list) -> tuple:
    returns = [r for row in rows for r in row["returns"]]
    return float(np.mean(returns)), float(np.std(returns))


def task_method_seed_machine(row: dict) -> tuple:
    return (row["task"], row["method"], row["seed"], machine_of(row))


def finetuned(rows: list) -> str:
    """In how many of the runs fine-tuning returned another tree than it was given (its
    stage line says "kept the extracted tree" otherwise)."""
    lines = [next((n for n in r.get("notes", []) if n.strip().startswith("finetune:")), None) for r in rows]
    ran = [line for line in lines if line is not None]
    return f"{sum('kept' not in line for line in ran)} / {len(ran)}" if ran else "—"


def render(data: dict, every: bool = False) -> str:
    """The README's table: each task's runs with today's defaults beside PPO's; ``every``:
    the runs of every setting tried as well (docs/generalisation.md)."""
    rows = data["rows"] if every else [r for r in data["rows"] if r["method"] in ("ours", "ppo")]
    tasks = sorted({r["task"] for r in rows}, key=lambda t: [r["task"] for r in rows].index(t))
    lines = [
        f"Generalisation suite, each row's machine in its column; Python 3.11.7; the last run {data['date']}; {data['episodes']} hard-tree episodes per seed.",
        "",
        "| task | kind | budget | btc settings | machine | seeds | ours: hard tree | ours: soft policy (training) | gap soft − hard | fine-tuning changed the tree | SB3 PPO (defaults) | ours train s | PPO train s |",
        "|---|---|---:|---|---|---:|---|---:|---:|---:|---|---:|---:|",
    ]
    variants = sorted(
        {(r["method"], machine_of(r)) for r in rows if r["method"].startswith("ours")}, key=lambda v: (len(v[0]), v[1], v[0])
    )  # ties by name: a set has no order
    for task, (variant, machine) in [(t, v) for t in tasks for v in variants]:
        ours = [r for r in rows if r["task"] == task and r["method"] == variant and machine_of(r) == machine]
        ppo = [r for r in rows if r["task"] == task and r["method"] == "ppo"]
        if not ours:
            continue
        kind = next((r.get("kind") for r in rows if r["task"] == task and r.get("kind")), "")
        budget = (ours or ppo)[0]["budget"]
        label = variant.removeprefix("ours").removeprefix(", ") or "defaults"
        cells = [task, kind, f"{budget:,}", label, machine.removesuffix(", 2 cores"), str(len(ours))]
        if ours:
            m, s = pooled(ours)
            soft = [r["soft"] for r in ours if r["soft"] is not None]
            soft_mean = float(np.mean(soft)) if soft else float("nan")
            cells += [f"{m:.2f} ± {s:.2f}", f"{soft_mean:.2f}", f"{soft_mean - m:.2f}", finetuned(ours)]
        else:
            cells += ["", "", "", ""]
        if ppo:
            m, s = pooled(ppo)
            cells.append(f"{m:.2f} ± {s:.2f} ({len(ppo)} seed{'s' if len(ppo) != 1 else ''})")
        else:
            cells.append("")
        cells.append(f"{np.mean([r['train_s'] for r in ours]):.0f}" if ours else "")
        cells.append(f"{np.mean([r['train_s'] for r in ppo]):.0f}" if ppo else "")
        lines.append("| " + " | ".join(cells) + " |")
    commands = sorted({r["command"] for r in rows if r.get("command")})
    lines += ["", "Commands (each row records its own; result files merged):", "", *[f"    {c}" for c in commands]]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", type=lambda s: s.split(","), default=None, help="comma-separated task names (default: all)")
    ap.add_argument("--methods", type=lambda s: s.split(","), default=["ours", "ppo"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=EPISODES)
    ap.add_argument(
        "--set", dest="sets", action="append", default=[], metavar="KEY=VALUE", help="a synth setting for our runs (repeatable)"
    )
    ap.add_argument("--out", type=Path, default=None, help="result file; rows are added to it (same task, method and seed replaced)")
    ap.add_argument("--render", type=Path, default=None, help="print the README table of a result file and exit")
    ap.add_argument("--every", action="store_true", help="with --render: every setting's rows (docs/generalisation.md's table)")
    ap.add_argument("--merge", type=Path, action="append", default=[], help="add a result file's rows to --out and exit (repeatable)")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text()), every=args.every), end="")
        return
    if args.merge:
        if args.out is None:
            raise SystemExit("--merge needs --out: the result file the rows go into")
        data = json.loads(args.out.read_text())
        for path in args.merge:
            other = json.loads(path.read_text())
            data["rows"] = with_rows(data["rows"], other["rows"], task_method_seed_machine)
            data["date"] = max(data["date"], other["date"])  # the table's "last run"
        args.out.write_text(json.dumps(data, indent=1) + "\n")
        print(render(data), end="")
        return
    data = {"rows": []}
    if args.out and args.out.exists():
        data = json.loads(args.out.read_text())
    data.update(machine=f"{cpu()}, Python {platform.python_version()}", date=datetime.date.today().isoformat(), episodes=args.episodes)
    runners = {"ours": run_ours, "ppo": run_ppo}
    settings = dict(setting(item) for item in args.sets)  # each of its setting's type: depth = 4, gamma = 0.99
    for path in task_files(args.tasks):
        kind = kind_of(btc.load(path))
        for method in args.methods:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                row = runners[method](path, seed, args.episodes, settings if method == "ours" else None)
                row["kind"] = kind
                row["command"] = "python benchmarks/new_tasks.py " + " ".join(argv if argv is not None else sys.argv[1:])
                data["rows"] = with_rows(data["rows"], [row], task_method_seed_machine)
                extra = f", soft {row['soft']:.2f}" if row.get("soft") is not None else ""
                print(
                    f"{row['task']} {method} seed {seed}: {row['mean']:.2f} ± {row['std']:.2f}{extra} ({row['train_s']:.0f} s)", flush=True
                )
                if args.out:
                    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data), end="")


if __name__ == "__main__":
    main()
