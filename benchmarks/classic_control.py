"""The paper's classic-control results (Table 2 and the continuous tasks of §4.2.1) and the
extraction ablation (Table 4), measured here: btc's synthesized trees beside
stable-baselines3 PPO, DQN (discrete tasks) and SAC (continuous tasks), trained in the same
run with rl-baselines3-zoo's hyperparameters on the same step budget, 3 seeds each.

Every agent is scored deterministically (greedy action; the tree's hard semantics) over
the same N evaluation episodes: episode i starts from ``reset(seed=EVAL_SEED + i)``, as
:func:`btc.evaluate` does.  The table shows mean ± std pooled over
all seeds' episodes, the spread of the per-seed means, environment steps and wall time of
training (evaluation excluded), and the time as a ratio of PPO's on the same task in the
same run.

    pip install -e '.[baselines]'
    python benchmarks/classic_control.py                 # everything: hours on 2 cores
    python benchmarks/classic_control.py --quick         # a smoke run: tiny budgets
    python benchmarks/classic_control.py --tasks CartPole-v1 --methods ppo,ours --episodes 100

Methods can run separately, each into its own result file (raw per-seed results, appended
as each seed finishes, so a partial run survives), and the tables are rendered from the
merged files without training anything:

    python benchmarks/classic_control.py --methods ppo,dqn,sac --out benchmarks/results/baselines.json
    python benchmarks/classic_control.py --methods ours,ablation --out benchmarks/results/ours.json
    python benchmarks/classic_control.py --render benchmarks/results/*.json

Our column calls ``btc.synthesize(path, seed=, extract=, eval_episodes=)`` with the
example file's own search, fine-tune and polish budgets (``--steps`` rescales them, keeping their ratios); ``nopolish`` runs the
same pipeline with the polishing steps given to fine-tuning; it reports the pipeline's
training env steps, its hard-tree score and the pruned tree's size.  stable-baselines3 is an optional extra
(``baselines``), never a dependency of btc itself.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py

import btc

ROOT = Path(__file__).resolve().parent.parent
EVAL_SEED = 0


@dataclass(frozen=True)
class Bench:
    env_id: str
    example: str  # the .bt file our column synthesizes from
    steps: int  # the environment-step budget every method gets
    paper: float  # the paper's score for its own method
    discrete: bool


# The step budget per task: the search + fine-tune budget of the task's example file (its
# synth block), given to every method alike.  The paper states budgets only for the
# ablation (Table 4: convergence after 2.3e4 steps on MountainCarContinuous, 5.7e4 on
# Pendulum), which these budgets exceed; rl-zoo's own budgets (n_timesteps) are replaced
# by these, and its schedules (lin_…, exploration_fraction) scale with them.
BENCHES = [
    Bench("CartPole-v1", "examples/cartpole.bt", 150_000, 449.70, True),
    Bench("Acrobot-v1", "examples/acrobot.bt", 150_000, -84.30, True),
    Bench("MountainCar-v0", "examples/mountaincar.bt", 300_000, -145.22, True),
    Bench("MountainCarContinuous-v0", "examples/mountaincar_continuous.bt", 150_000, 92.26, False),
    Bench("Pendulum-v1", "examples/pendulum.bt", 300_000, -272.60, False),
]
ABLATION_TASKS = ("MountainCarContinuous-v0", "Pendulum-v1")
ABLATION_METHODS = {
    "fallback, ascending": btc.Extract("fallback", 0.1, "ascending"),
    "fallback, descending": btc.Extract("fallback", 0.1, "descending"),
    "greedy": btc.Extract("greedy"),
}
NO_POLISH = "ours, no polish"
# Table 2's baselines (DDQN in the paper; DQN here), for the discrete tasks.
PAPER_BASELINES = {
    ("CartPole-v1", "ppo"): 500.00,
    ("CartPole-v1", "dqn"): 500.00,
    ("Acrobot-v1", "ppo"): -89.75,
    ("Acrobot-v1", "dqn"): -92.94,
    ("MountainCar-v0", "ppo"): -167.09,
    ("MountainCar-v0", "dqn"): -150.90,
}
PAPER_GREEDY = {"MountainCarContinuous-v0": 83.89, "Pendulum-v1": -1020.70}


def lin(value: float):
    """rl-zoo's ``lin_X``: linear decay from X to 0 over training."""
    return lambda progress_remaining: progress_remaining * value


# rl-baselines3-zoo hyperparams/{ppo,dqn,sac}.yml, without n_timesteps.  "normalize" is
# rl-zoo's VecNormalize of observations and rewards; policy_kwargs as the zoo gives them.
ZOO = {
    ("ppo", "CartPole-v1"): dict(
        n_envs=8,
        n_steps=32,
        batch_size=256,
        gae_lambda=0.8,
        gamma=0.98,
        n_epochs=20,
        ent_coef=0.0,
        learning_rate=lin(0.001),
        clip_range=lin(0.2),
    ),
    ("ppo", "Acrobot-v1"): dict(normalize=True, n_envs=16, n_steps=256, gae_lambda=0.94, gamma=0.99, n_epochs=4, ent_coef=0.0),
    ("ppo", "MountainCar-v0"): dict(normalize=True, n_envs=16, n_steps=16, gae_lambda=0.98, gamma=0.99, n_epochs=4, ent_coef=0.0),
    ("ppo", "MountainCarContinuous-v0"): dict(
        normalize=True,
        n_envs=1,
        batch_size=256,
        n_steps=8,
        gamma=0.9999,
        learning_rate=7.77e-05,
        ent_coef=0.00429,
        clip_range=0.1,
        n_epochs=10,
        gae_lambda=0.9,
        max_grad_norm=5,
        vf_coef=0.19,
        use_sde=True,
        policy_kwargs=dict(log_std_init=-3.29, ortho_init=False),
    ),
    ("ppo", "Pendulum-v1"): dict(
        n_envs=4,
        n_steps=1024,
        gae_lambda=0.95,
        gamma=0.9,
        n_epochs=10,
        ent_coef=0.0,
        learning_rate=1e-3,
        clip_range=0.2,
        use_sde=True,
        sde_sample_freq=4,
    ),
    ("dqn", "CartPole-v1"): dict(
        learning_rate=2.3e-3,
        batch_size=64,
        buffer_size=100_000,
        learning_starts=1000,
        gamma=0.99,
        target_update_interval=10,
        train_freq=256,
        gradient_steps=128,
        exploration_fraction=0.16,
        exploration_final_eps=0.04,
        policy_kwargs=dict(net_arch=[256, 256]),
    ),
    ("dqn", "Acrobot-v1"): dict(
        learning_rate=6.3e-4,
        batch_size=128,
        buffer_size=50_000,
        learning_starts=0,
        gamma=0.99,
        target_update_interval=250,
        train_freq=4,
        gradient_steps=-1,
        exploration_fraction=0.12,
        exploration_final_eps=0.1,
        policy_kwargs=dict(net_arch=[256, 256]),
    ),
    ("dqn", "MountainCar-v0"): dict(
        learning_rate=4e-3,
        batch_size=128,
        buffer_size=10_000,
        learning_starts=1000,
        gamma=0.98,
        target_update_interval=600,
        train_freq=16,
        gradient_steps=8,
        exploration_fraction=0.2,
        exploration_final_eps=0.07,
        policy_kwargs=dict(net_arch=[256, 256]),
    ),
    ("sac", "MountainCarContinuous-v0"): dict(
        learning_rate=3e-4,
        buffer_size=50_000,
        batch_size=512,
        ent_coef=0.1,
        train_freq=32,
        gradient_steps=32,
        gamma=0.9999,
        tau=0.01,
        learning_starts=0,
        use_sde=True,
        policy_kwargs=dict(log_std_init=-3.67, net_arch=[64, 64]),
    ),
    ("sac", "Pendulum-v1"): dict(learning_rate=1e-3),
}


@dataclass
class Run:
    returns: list
    env_steps: int
    wall_s: float  # training wall time, evaluation excluded
    nodes: int | None = None
    params: int | None = None

    def record(self, task: str, method: str, seed: int, budget: int, **extra) -> dict:
        """One row of a result file: everything the tables need, and the raw returns."""
        return dict(
            task=task,
            method=method,
            seed=seed,
            budget=budget,
            env_steps=int(self.env_steps),
            mean=float(np.mean(self.returns)),
            std=float(np.std(self.returns)),
            episodes=len(self.returns),
            train_s=round(self.wall_s, 2),
            nodes=self.nodes,
            params=self.params,
            **extra,
            returns=[round(float(r), 4) for r in self.returns],
        )


# ---- stable-baselines3 ---------------------------------------------------------------


def train_baseline(method: str, bench: Bench, seed: int, steps: int, callback=None):
    """rl-zoo's agent trained for ``steps``; returns its deterministic policy (``act``), the
    steps trained and the wall time.  ``callback``: an SB3 callback for ``learn``."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    kwargs = dict(ZOO[method, bench.env_id])
    normalize = kwargs.pop("normalize", False)
    n_envs = kwargs.pop("n_envs", 1)
    env = make_vec_env(bench.env_id, n_envs=n_envs, seed=seed)
    if normalize:
        env = VecNormalize(env, gamma=kwargs.get("gamma", 0.99))
    algo = {"ppo": sb3.PPO, "dqn": sb3.DQN, "sac": sb3.SAC}[method]
    start = time.perf_counter()
    with warnings.catch_warnings():  # rl-zoo's MountainCarContinuous batch exceeds its rollout, as tuned
        warnings.filterwarnings("ignore", message="You have specified a mini-batch size")
        model = algo("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **kwargs)
    model.learn(total_timesteps=steps, callback=callback)
    wall = time.perf_counter() - start
    if normalize:
        env.training = False
    return deterministic_policy(model), model.num_timesteps, wall


def deterministic_policy(model):
    """The agent's greedy action for a batch of raw observations (normalised first where
    it trains on VecNormalize's)."""
    from stable_baselines3.common.vec_env import VecNormalize

    env = model.get_env()

    def act(obs):
        if isinstance(env, VecNormalize):
            obs = env.normalize_obs(obs)
        action, _ = model.predict(obs, deterministic=True)
        return action

    return act


def score_baseline(act, env_id: str, episodes: int, batch: int = 100, seed: int = EVAL_SEED) -> list:
    """The returns of episodes ``seed + i``.  ``batch`` environments step side by side
    so that the policy is asked for a batch of actions at a time (each episode is the same
    as run alone; it only makes 1000 episodes affordable)."""
    import gymnasium as gym

    returns = []
    for first in range(0, episodes, batch):
        envs = [gym.make(env_id) for _ in range(min(batch, episodes - first))]
        try:
            obs = [env.reset(seed=seed + first + j)[0] for j, env in enumerate(envs)]
            totals = [0.0] * len(envs)
            live = list(range(len(envs)))
            while live:
                actions = act(np.stack([obs[j] for j in live]))
                still = []
                for j, action in zip(live, actions):
                    obs[j], reward, terminated, truncated, _ = envs[j].step(action)
                    totals[j] += float(reward)
                    if not (terminated or truncated):
                        still.append(j)
                live = still
            returns += totals
        finally:
            for env in envs:
                env.close()
    return returns


def run_baseline(method: str, bench: Bench, seed: int, steps: int, episodes: int) -> Run:
    act, env_steps, wall = train_baseline(method, bench, seed, steps)
    return Run(score_baseline(act, bench.env_id, episodes), env_steps, wall)


# ---- ours ----------------------------------------------------------------------------


def run_ours(
    bench: Bench, seed: int, steps: int | None, episodes: int, extract=None, polished: bool = True, progress=None, anytime=None
) -> tuple:
    """Synthesize from the task's example file; returns the run and its step budget (search
    + fine-tune + polish).  Training time ends at the last training update (the final
    scoring excluded).  ``polished=False``: the polishing ablation, the polishing steps
    given to fine-tuning instead.  ``progress(stage, row)`` and ``anytime(stage, row,
    snapshot)``, if given, see every update (btc.synthesize's)."""
    path = str(ROOT / bench.example)
    synth = load_program(path).synth
    search, finetune, polish = synth.search, synth.finetune, synth.polish
    if steps is not None:  # rescale the file's budgets to ``steps``, keeping their ratio
        total = search + finetune + polish
        search, polish = max(1, round(steps * search / total)), round(steps * polish / total)
        finetune = steps - search - polish
    if not polished:
        finetune, polish = finetune + polish, 0
    last_update = [None]

    def watch(stage, row):
        if stage != "final":  # the training's clock stops at its last update
            last_update[0] = time.perf_counter()
        if progress is not None:
            progress(stage, row)

    start = time.perf_counter()
    # None: the file's own extraction; a method of the ablation alone, with no selection among methods
    settings = {} if extract is None else {"extract": extract, "select_extraction": 0}
    result = btc.synthesize(
        path,
        seed=seed,
        search=search,
        finetune=finetune,
        polish=polish,
        eval_episodes=episodes,
        progress=watch,
        anytime=anytime,
        **settings,
    )
    wall = (last_update[0] or time.perf_counter()) - start
    budget = result.config.total_steps
    return Run(result.score.returns, result.env_steps, wall, result.tree.n_nodes, result.tree.n_params), budget


# ---- tables --------------------------------------------------------------------------


def summary(rows: list) -> dict:
    pooled = np.concatenate([r["returns"] for r in rows])
    means = [r["mean"] for r in rows]
    out = {
        "score": f"{pooled.mean():.2f} ± {pooled.std():.2f}",
        "seeds": f"{len(rows)}: {min(means):.1f} … {max(means):.1f}" if len(rows) > 1 else f"1: {means[0]:.1f}",
        "budget": f"{rows[0]['budget']:,}",
        "steps": f"{np.mean([r['env_steps'] for r in rows]):,.0f}",
        "wall": float(np.mean([r["train_s"] for r in rows])),
        "size": "",
        "episodes": rows[0]["episodes"],
    }
    if rows[0].get("nodes") is not None:
        out["size"] = f"{np.mean([r['nodes'] for r in rows]):.0f} / {np.mean([r['params'] for r in rows]):.0f}"
    return out


def grouped(rows: list) -> dict:
    """(task, method) → {budget → rows}, the largest budget first."""
    out: dict = {}
    for r in rows:
        out.setdefault((r["task"], r["method"]), {}).setdefault(r["budget"], []).append(r)
    return {k: dict(sorted(v.items(), key=lambda kv: -kv[0])) for k, v in out.items()}


def machine() -> str:
    import torch

    versions = [f"Python {platform.python_version()}", f"torch {torch.__version__}"]
    try:
        import stable_baselines3

        versions.append(f"stable-baselines3 {stable_baselines3.__version__}")
    except ImportError:
        pass
    return f"{cpu()}, {platform.system()}; " + ", ".join(versions)


def distinct_machines(machines: set) -> list:
    """The machines, each once: a run whose venv lacked stable-baselines3 records the same
    machine without its version, a prefix of the line a baseline's run records."""
    return sorted(m for m in machines if not any(o != m and o.startswith(m) for o in machines))


def main_table(groups: dict, benches: list) -> list:
    lines = [
        "Mean return over the deterministic evaluation episodes of every seed, pooled (± std); the number of "
        "seeds and the range of per-seed means; the step budget and the env steps trained (mean per seed); "
        "training wall time per seed (evaluation excluded); time ÷ PPO's time on the task at the same budget; "
        "our tree's nodes / parameters; the paper's figure for the method (Table 2; DDQN for DQN).",
        "",
        "| task | method | score | seeds: means | budget | env steps | train s | time ÷ PPO | nodes / params | paper |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for bench in benches:
        ppo = groups.get((bench.env_id, "ppo"), {})
        for method in ("ours", "ppo", "dqn", "sac"):
            for budget, rows in groups.get((bench.env_id, method), {}).items():
                s = summary(rows)
                ratio = f"{s['wall'] / summary(ppo[budget])['wall']:.2f}" if budget in ppo else ""
                paper = bench.paper if method == "ours" else PAPER_BASELINES.get((bench.env_id, method))
                paper = "" if paper is None else f"{paper:g}"
                lines.append(
                    f"| {bench.env_id} | {method} | {s['score']} | {s['seeds']} | {s['budget']} | {s['steps']} | {s['wall']:.1f} | {ratio} | {s['size']} | {paper} |"
                )
    return lines


def ablation_table(groups: dict) -> list:
    lines = [
        "Extraction ablation: mean return over the evaluation episodes of every seed, pooled (± std).",
        "",
        "| task | extraction | score | seeds: means | budget | env steps | train s | nodes / params | paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id in ABLATION_TASKS:
        paper_ours = next(b.paper for b in BENCHES if b.env_id == env_id)
        for name in ABLATION_METHODS:
            for rows in groups.get((env_id, name), {}).values():
                s = summary(rows)
                paper = {"fallback, ascending": f"{paper_ours:g}", "greedy": f"{PAPER_GREEDY[env_id]:g}"}.get(name, "")
                lines.append(
                    f"| {env_id} | {name} | {s['score']} | {s['seeds']} | {s['budget']} | {s['steps']} | {s['wall']:.1f} | {s['size']} | {paper} |"
                )
    return lines


def load_program(path):
    return btc.load(path)


def polish_table(groups: dict) -> list:
    lines = [
        "Polishing ablation: the same pipeline without polishing, its steps given to fine-tuning, on the same seeds.",
        "",
        "| task | method | score | seeds: means | budget | env steps | train s | nodes / params |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for bench in BENCHES:
        if (bench.env_id, NO_POLISH) not in groups:
            continue
        seeds = {r["seed"] for rows in groups[(bench.env_id, NO_POLISH)].values() for r in rows}
        for method in ("ours", NO_POLISH):
            for rows in groups.get((bench.env_id, method), {}).values():
                rows = [r for r in rows if r["seed"] in seeds]  # the same seeds side by side
                if not rows:
                    continue
                s = summary(rows)
                lines.append(
                    f"| {bench.env_id} | {method} | {s['score']} | {s['seeds']} | {s['budget']} | {s['steps']} | {s['wall']:.1f} | {s['size']} |"
                )
    return lines


def render(rows: list) -> str:
    """Both markdown tables from result rows (of any number of files and runs)."""
    groups = grouped(rows)
    episodes = sorted({r["episodes"] for r in rows})
    machines = distinct_machines({r["machine"] for r in rows})
    dates = sorted({r["date"][:10] for r in rows})
    out = ["# Classic control: btc beside stable-baselines3 (rl-zoo hyperparameters)", ""]
    out += [
        f"Machine: {'; '.join(machines)}. Dates: {', '.join(dates)}. Evaluation episodes per seed: {', '.join(map(str, episodes))}.",
        "",
    ]
    commands = sorted({r["command"] for r in rows})
    out += ["Commands:", "", *[f"    {c}" for c in commands], ""]
    out += main_table(groups, BENCHES)
    if any(k[1] in ABLATION_METHODS for k in groups):
        out += [""] + ablation_table(groups)
    if any(k[1] == NO_POLISH for k in groups):
        out += [""] + polish_table(groups)
    return "\n".join(out) + "\n"


def load_rows(paths: list) -> list:
    rows = []
    for p in paths:
        rows += json.loads(Path(p).read_text(encoding="utf-8"))["runs"]
    return rows


def save_row(path: str, row: dict) -> None:
    """Append ``row`` to the result file, replacing an earlier row of the same task, method,
    seed and budget (a rerun)."""
    file = Path(path)
    rows = json.loads(file.read_text(encoding="utf-8"))["runs"] if file.exists() else []
    key = lambda r: (r["task"], r["method"], r["seed"], r["budget"])  # noqa: E731
    rows = [r for r in rows if key(r) != key(row)] + [row]
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_suffix(".tmp")
    tmp.write_text(json.dumps({"runs": rows}, indent=1) + "\n", encoding="utf-8")
    tmp.replace(file)


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default=",".join(b.env_id for b in BENCHES), help="comma-separated env ids")
    ap.add_argument(
        "--methods",
        default="ours,ppo,dqn,sac,ablation,nopolish",
        help="comma-separated: ours, ppo, dqn, sac, ablation (extraction), nopolish (ours without polishing)",
    )
    ap.add_argument(
        "--extractions",
        default="ascending,descending,greedy",
        help="the extraction ablation's variants, comma-separated: ascending, descending (fallback extraction's orders), greedy",
    )
    ap.add_argument("--seeds", type=int, default=3, help="how many seeds, from --first-seed on")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=1000, help="evaluation episodes per trained agent")
    ap.add_argument("--steps", type=int, default=None, help="override every task's step budget")
    ap.add_argument("--quick", action="store_true", help="smoke run: 1 seed, 3 episodes, 2,000 steps")
    ap.add_argument("--out", default=None, help="append the raw per-seed results to this JSON file as they finish")
    ap.add_argument("--render", nargs="+", metavar="FILE.json", help="print the tables of these result files; train nothing")
    args = ap.parse_args(argv)
    short = {name.split()[-1]: name for name in ABLATION_METHODS}  # "fallback, ascending" → ascending
    unknown = [name for name in args.extractions.split(",") if name.strip() not in short]
    if unknown:
        ap.error(f"unknown extraction {unknown[0]!r}; the variants are " + ", ".join(short))
    args.extractions = [short[name.strip()] for name in args.extractions.split(",")]
    if args.quick:
        args.seeds, args.episodes, args.steps = 1, 3, args.steps or 2_000
    return args


def main(argv=None) -> str:
    import torch

    torch.set_num_threads(1)
    args = parse_args(argv)
    if args.render:
        text = render(load_rows(args.render))
        print(text)
        return text
    wanted = args.tasks.split(",")
    unknown = set(wanted) - {b.env_id for b in BENCHES}
    if unknown:
        raise SystemExit(f"unknown task(s) {', '.join(sorted(unknown))}; the tasks are {', '.join(b.env_id for b in BENCHES)}")
    benches = [b for b in BENCHES if b.env_id in wanted]
    methods = args.methods.split(",")
    command = " ".join(["python benchmarks/classic_control.py", *(sys.argv[1:] if argv is None else argv)])
    where = machine()
    rows: list = []

    def done(bench, method, seed, run, budget):
        date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        row = run.record(bench.env_id, method, seed, budget, machine=where, date=date, command=command)
        rows.append(row)
        if args.out:
            save_row(args.out, row)
        print(
            f"{bench.env_id} {method} seed {seed}: {row['mean']:.2f} ± {row['std']:.2f} after {row['env_steps']} steps in {run.wall_s:.1f}s",
            file=sys.stderr,
        )

    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for bench in benches:
        steps = args.steps or bench.steps
        for method in methods:
            if method == "ours":
                for seed in seeds:
                    done(bench, method, seed, *run_ours(bench, seed, args.steps, args.episodes))
            elif (method, bench.env_id) in ZOO:
                for seed in seeds:
                    done(bench, method, seed, run_baseline(method, bench, seed, steps, args.episodes), steps)
            # else: DQN on a continuous task, SAC on a discrete one
        if "ablation" in methods and bench.env_id in ABLATION_TASKS:
            for name in args.extractions:
                extract = ABLATION_METHODS[name]
                for seed in seeds:
                    done(bench, name, seed, *run_ours(bench, seed, args.steps, args.episodes, extract=extract))
        if "nopolish" in methods and load_program(ROOT / bench.example).synth.polish > 0:
            for seed in seeds:
                done(bench, NO_POLISH, seed, *run_ours(bench, seed, args.steps, args.episodes, polished=False))
    text = render(rows) if rows else ""
    print(text)
    return text


if __name__ == "__main__":
    main()
