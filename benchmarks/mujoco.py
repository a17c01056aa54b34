"""The MuJoCo rows of the paper (Fig. 6, Table 8), measured here: for each task, a tree is
synthesized from its example (``btc.synthesize`` on examples/pusher.bt or
examples/halfcheetah_hurdle.bt, the example's synth block and its shipped skills) beside
stable-baselines3 PPO with its defaults (``MlpPolicy`` on the raw observation) trained for
the same environment steps as the example's synth block, on the example's own environment.
The skills' training steps are not in that budget: the table shows them apart (from their
manifests under examples/skills/).

- ``pusher`` (Pusher-v5): the final object-to-goal distance, ``norm(obs[17:20] -
  obs[20:23])`` of each episode's last observation (the example's ``report
  final_distance``), mean ± std over the episodes, and the return.
- ``hurdle`` (btc/HalfCheetahHurdle-v0): the success rate (the target reached) on the
  training course and on Table 8's variants, each scored by ``btc.evaluate(tree,
  env='gym(...)')`` with the tree unchanged: 6 and 9 hurdles, 2×, 5×, 7.5× and 10× height.
  ``--methods paper`` scores the example's ``tree paper`` (the paper's mix) on the same cells.
- ``ant_goal`` (btc/AntGoal-v0, examples/ant_goal.bt) and ``ant_maze`` (btc/AntMaze-v0,
  examples/ant_maze.bt): the final distance to the goal (the examples' ``report
  final_distance``) and the success rate; the maze's tree is also scored, unchanged, on
  Table 7's rescaled mazes (``scale`` 0.8, 1.2, 1.5, 1.8), with the final distance
  normalised by the goal's distance from the start.  ``--methods greedy`` synthesizes with
  greedy extraction (Table 4's ablation), ``--methods hand`` scores the example's ``tree
  manhattan`` (along x to the goal's x, then along y), and both tables give each tree's
  parameter count beside the PPO network's.

``--methods sac`` trains stable-baselines3 SAC with its defaults on the same budget (a
gradient step per environment step: fits in time on Pusher and the hurdles, not on the Ant's
500,000 steps).  ``--methods zero`` (Pusher) acts with zeros throughout: the object's starting distance, for
reference.  ``--methods ppo_skills`` trains PPO for the synth budget plus the skills' own
training steps: what the whole pipeline spent.

Episode i of every score starts from ``reset(seed=i)``; each seed's figures are pooled over
its episodes, and the seeds' episodes pooled in the table.

    python benchmarks/mujoco.py --tasks pusher --methods ours,ppo,zero --seeds 3 --episodes 100 --out benchmarks/results/mujoco.json
    python benchmarks/mujoco.py --tasks hurdle --methods ours,paper --seeds 1 --episodes 50 --out benchmarks/results/mujoco.json
    python benchmarks/mujoco.py --render benchmarks/results/mujoco.json

Rows are added to ``--out`` (the same task, method and seed replaced); ``--merge FILE --out
OUT`` adds another run's rows (runs in parallel write files of their own).  Needs the
``baselines`` extra for PPO.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: mujoco itself, not this file)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py
from _results import task_method_seed, with_rows  # benchmarks/_results.py
from _settings import setting  # benchmarks/_settings.py

import btc

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
TASKS = {
    "pusher": EXAMPLES / "pusher.bt",
    "hurdle": EXAMPLES / "halfcheetah_hurdle.bt",
    "ant_goal": EXAMPLES / "ant_goal.bt",
    "ant_maze": EXAMPLES / "ant_maze.bt",
}
ANT = ("ant_goal", "ant_maze")
EPISODES = 100

# Table 8's cells: (label, btc/HalfCheetahHurdle-v0's keyword arguments); the first is the
# training course (the example's environment: its reward without the control cost).
HURDLE_CELLS = [
    ("original", {}),
    ("6 hurdles", {"hurdles": 6}),
    ("9 hurdles", {"hurdles": 9}),
    ("2x height", {"height_scale": 2.0}),
    ("5x height", {"height_scale": 5.0}),
    ("7.5x height", {"height_scale": 7.5}),
    ("10x height", {"height_scale": 10.0}),
]


# Table 7's mazes: (label, btc/AntMaze-v0's keyword arguments); the first is the training maze.
MAZE_CELLS = [("original", {}), ("0.8x", {"scale": 0.8}), ("1.2x", {"scale": 1.2}), ("1.5x", {"scale": 1.5}), ("1.8x", {"scale": 1.8})]


def task_cells(task: str) -> list:
    """The environments a task's tree is scored in: (label, keyword arguments)."""
    return {"hurdle": HURDLE_CELLS, "ant_maze": MAZE_CELLS}.get(task, [(task, {})])


ENV_IDS = {"hurdle": "btc/HalfCheetahHurdle-v0", "ant_goal": "btc/AntGoal-v0", "ant_maze": "btc/AntMaze-v0"}


def cell_kwargs(task: str, cell: dict) -> dict:
    """A cell's keyword arguments for its task's environment (the examples' own included)."""
    return hurdle_kwargs(cell) if task == "hurdle" else dict(cell)


def cell_env(task: str, cell: dict) -> str:
    """A cell's environment in the language's env expression, for ``btc.evaluate(env=...)``."""
    return f'gym("{ENV_IDS[task]}"' + "".join(f", {k} = {v}" for k, v in cell_kwargs(task, cell).items()) + ")"


def hurdle_kwargs(cell: dict) -> dict:
    return {"ctrl_cost_weight": 0.0, **cell}


def final_distance(obs: np.ndarray) -> float:
    """Pusher-v5's object-to-goal distance in an observation (the example's report)."""
    return float(np.linalg.norm(obs[17:20] - obs[20:23]))


def skill_budget(program) -> dict:
    """The skills' own training, from their manifests: steps and seconds per skill."""
    out = {}
    for name, spec in sorted(program.skills.items()):
        manifest = json.loads(Path(spec.manifest_path).read_text())
        params = sum(int(np.prod(shape)) for key, shape in manifest["weights"]["tensors"].items() if key.startswith("layers."))
        out[name] = dict(
            steps=manifest["training"]["steps"], seconds=manifest["training"]["seconds"], score=manifest["score"]["mean"], params=params
        )
    return out


def tree_cells(task: str, tree, score, episodes: int) -> dict:
    """Each cell's figures for a btc tree, ``score`` its score on the training environment."""
    if task == "pusher":
        values = [float(v) for v in score.metrics["final_distance"]]
        return {"pusher": dict(final_distance=values, returns=[float(r) for r in score.returns])}
    cells = {}
    for i, (label, cell) in enumerate(task_cells(task)):
        s = score if i == 0 else btc.evaluate(tree, env=cell_env(task, cell), episodes=episodes, seed=0)
        cells[label] = dict(success=float(s.success_rate), returns=[float(r) for r in s.returns])
        for name in ("final_distance", "normalised_distance"):
            if name in s.metrics:
                cells[label][name] = [float(v) for v in s.metrics[name]]
    return cells


def run_ours(task: str, seed: int, episodes: int, settings: dict | None = None, method: str = "ours") -> dict:
    program = btc.load(TASKS[task])
    result = btc.synthesize(program, seed=seed, eval_episodes=episodes, **(settings or {}))
    start = time.perf_counter()
    cells = tree_cells(task, result, result.score, episodes)
    return dict(
        task=task,
        method=method,
        params=result.tree.n_params,
        seed=seed,
        budget=result.config.total_steps,
        env_steps=result.env_steps,
        train_s=round(result.seconds, 2),  # the final evaluation on the training environment included
        eval_s=round(time.perf_counter() - start, 2),
        tree=btc.show(result),
        notes=[s.line() for s in result.stages],
        skills=skill_budget(program),
        cells=cells,
    )


def run_greedy(task: str, seed: int, episodes: int, settings: dict | None = None) -> dict:
    """Synthesis with greedy extraction (the likeliest production at every position)."""
    return run_ours(task, seed, episodes, {**(settings or {}), "extract": btc.Extract("greedy")}, method="greedy")


def run_paper(task: str, seed: int, episodes: int, settings: dict | None = None, method: str = "paper") -> dict:
    """The example's ``tree paper`` (HalfCheetah) or ``tree manhattan`` (Ant; ``method``
    "hand"), the file's first tree, scored on the same cells."""
    program = btc.load(TASKS[task])
    name = {"paper": "paper", "hand": "manhattan"}[method]
    start = time.perf_counter()
    score = btc.evaluate(program, tree=name, episodes=episodes, seed=0)
    cells = tree_cells(task, program, score, episodes)
    return dict(
        task=task,
        method=method,
        params=next(t for t in program.trees if t.name == name).n_params,
        seed=seed,
        budget=0,
        env_steps=0,
        train_s=0.0,
        eval_s=round(time.perf_counter() - start, 2),
        tree=btc.show(program, tree=name),
        skills=skill_budget(program),
        cells=cells,
    )


def sb3_episodes(model, make, episodes: int) -> tuple:
    """The trained PPO's or SAC's deterministic episodes: their returns, last observations and infos."""
    returns, last_obs, last_info = [], [], []
    env = make()
    for i in range(episodes):
        obs, info = env.reset(seed=i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        last_obs.append(obs)
        last_info.append(info)
    env.close()
    return returns, last_obs, last_info


def run_ppo(task: str, seed: int, episodes: int, settings: dict | None = None, steps: int | None = None) -> dict:
    return run_sb3(task, seed, episodes, steps, "ppo")


def run_sac(task: str, seed: int, episodes: int, settings: dict | None = None) -> dict:
    """SB3 SAC with its defaults on the synth budget (a gradient step per environment step)."""
    return run_sb3(task, seed, episodes, None, "sac")


def run_sb3(task: str, seed: int, episodes: int, steps: int | None, algorithm: str) -> dict:
    """stable-baselines3's PPO or SAC, defaults and ``MlpPolicy``, trained for ``steps``
    (default: the example's synth budget) on the example's environment, then scored by its
    deterministic policy."""
    import gymnasium as gym
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.env_util import make_vec_env

    program = btc.load(TASKS[task])
    budget = steps if steps is not None else program.synth.total_steps
    env = make_vec_env(lambda: program.make_env(), n_envs=1, seed=seed)
    start = time.perf_counter()
    model = (PPO if algorithm == "ppo" else SAC)("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    model.learn(total_timesteps=budget)
    wall = time.perf_counter() - start
    start = time.perf_counter()
    if task == "pusher":
        returns, last_obs, _ = sb3_episodes(model, program.make_env, episodes)
        cells = {"pusher": dict(final_distance=[final_distance(o) for o in last_obs], returns=returns)}
    else:
        cells = {}
        for label, cell in task_cells(task):
            kwargs = cell_kwargs(task, cell)
            returns, last_obs, infos = sb3_episodes(model, lambda kw=kwargs: gym.make(ENV_IDS[task], **kw), episodes)
            cells[label] = dict(success=float(np.mean([bool(i.get("success", 0)) for i in infos])), returns=returns)
            if task in ANT:  # the examples' reports, from the last step's info and observation
                cells[label]["final_distance"] = [float(i["distance"]) for i in infos]
                cells[label]["normalised_distance"] = [float(i["distance"] / np.linalg.norm(o[29:31])) for i, o in zip(infos, last_obs)]
    if algorithm == "ppo":
        actor = [model.policy.mlp_extractor.policy_net, model.policy.action_net]
        params = sum(p.numel() for m in actor for p in m.parameters()) + model.policy.log_std.numel()
    else:  # the actor network (its mean and log-std heads), not the critics
        params = sum(p.numel() for p in model.policy.actor.parameters())
    return dict(
        task=task,
        method=algorithm,
        params=params,
        seed=seed,
        budget=budget,
        env_steps=int(model.num_timesteps),
        train_s=round(wall, 2),
        eval_s=round(time.perf_counter() - start, 2),
        skills={},
        cells=cells,
    )


def run_ppo_skills(task: str, seed: int, episodes: int, settings: dict | None = None) -> dict:
    """SB3 PPO trained for the synth budget plus the skills' own training steps."""
    program = btc.load(TASKS[task])
    steps = program.synth.total_steps + sum(s["steps"] for s in skill_budget(program).values())
    return {**run_ppo(task, seed, episodes, steps=steps), "method": "ppo_skills"}


def run_zero(task: str, seed: int, episodes: int, settings: dict | None = None) -> dict:
    """The zero action throughout (Pusher: the object stays where it starts), for reference."""
    program = btc.load(TASKS[task])
    env = program.make_env()
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    returns, last_obs = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=i)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(zero)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        last_obs.append(obs)
    cells = {"pusher": dict(final_distance=[final_distance(o) for o in last_obs], returns=returns)}
    return dict(task=task, method="zero", seed=0, budget=0, env_steps=0, train_s=0.0, eval_s=0.0, skills={}, cells=cells)


def run_hand(task: str, seed: int, episodes: int, settings: dict | None = None) -> dict:
    """The Ant examples' ``tree manhattan``, for reference."""
    return run_paper(task, seed, episodes, settings, method="hand")


RUNNERS = {
    "ours": run_ours,
    "greedy": run_greedy,
    "ppo": run_ppo,
    "sac": run_sac,
    "ppo_skills": run_ppo_skills,
    "paper": run_paper,
    "hand": run_hand,
    "zero": run_zero,
}
LABELS = {
    "ours": "ours (btc.synthesize)",
    "ppo": "SB3 PPO (defaults)",
    "sac": "SB3 SAC (defaults)",
    "ppo_skills": "SB3 PPO (defaults), on the synth and the skills' steps",
    "greedy": "ours, greedy extraction",
    "paper": "the paper's tree",
    "hand": "hand-written tree (x first, then y)",
    "zero": "zero action (the start)",
}


def pooled(rows: list, cell: str, key: str) -> tuple:
    values = [v for row in rows for v in row["cells"][cell][key]]
    return float(np.mean(values)), float(np.std(values))


def skills_cell(rows: list) -> str:
    skills = rows[0].get("skills") or {}
    if not skills:
        return "none"
    steps = sum(s["steps"] for s in skills.values())
    seconds = sum(s["seconds"] for s in skills.values())
    return f"{steps:,} ({', '.join(skills)}; {seconds:.0f} s)"


def row_head(method: str, group: list, episodes: int) -> str:
    """A table row's first five cells: method, seeds, episodes, env steps, the skills' steps."""
    label = LABELS[base_method(method)] + method[len(base_method(method)) :]
    return f"| {label} | {len(group)} | {episodes} | {group[0]['budget']:,} | {skills_cell(group)} |"


def train_cell(group: list) -> str:
    return f" {np.mean([g['train_s'] for g in group]):.0f} |"


def params_cell(rows: list) -> str:
    """The tree's own parameters (and its skills' beside them), or the PPO policy network's."""
    counts = sorted({r["params"] for r in rows if r.get("params") is not None})
    if not counts:
        return "—"
    skills = sum(s.get("params", 0) for s in (rows[0].get("skills") or {}).values())
    return "–".join(f"{c:,}" for c in (counts[0], counts[-1])[: len(counts)]) + (f" (+ skills' {skills:,})" if skills else "")


def base_method(method: str) -> str:
    """``ours`` of ``ours, log_std = 0.0`` (a run with ``--set``)."""
    return method.split(",")[0]


def groups(rows: list, task: str) -> list:
    """(method, rows) in RUNNERS' order, each method's ``--set`` variants after it."""
    present = {r["method"] for r in rows if r["task"] == task}
    methods = sorted(present, key=lambda m: (list(RUNNERS).index(base_method(m)), m != base_method(m), m))
    return [(m, [r for r in rows if r["task"] == task and r["method"] == m]) for m in methods]


def provenance(data: dict, task: str) -> str:
    """Where and when a task's rows ran (rows from before rows recorded it: the file's)."""
    rows = [r for r in data["rows"] if r["task"] == task]
    machines = sorted({r.get("machine", data["machine"]) for r in rows})
    dates = sorted({r.get("date", data["date"]) for r in rows})
    return f"{'; '.join(machines)}; {', '.join(dates)}"


def render(data: dict) -> str:
    rows = data["rows"]
    lines = ["MuJoCo tasks; episode i from reset(seed=i), the seeds' episodes pooled; each table's machine and date under its title."]
    if any(r["task"] == "pusher" for r in rows):
        lines += [
            "",
            "Pusher-v5, final object-to-goal distance (lower is better):",
            f"Ran on {provenance(data, 'pusher')}.",
            "",
            "| method | seeds | episodes | env steps | skills' training steps | final distance | closer / farther than zero action | return | train s |",
            "|---|---:|---:|---:|---|---|---|---|---:|",
        ]
        zero = next((r["cells"]["pusher"]["final_distance"] for r in rows if r["task"] == "pusher" and r["method"] == "zero"), None)
        for method, group in groups(rows, "pusher"):
            d, ds = pooled(group, "pusher", "final_distance")
            r, rs = pooled(group, "pusher", "returns")
            n = len(group[0]["cells"]["pusher"]["returns"])
            versus = ""
            if zero is not None and method != "zero" and all(len(g["cells"]["pusher"]["final_distance"]) <= len(zero) for g in group):
                # episode i against the zero action's episode i (the same reset), by more than 1 mm
                pairs = [(a, zero[i]) for g in group for i, a in enumerate(g["cells"]["pusher"]["final_distance"])]
                versus = f"{np.mean([a < b - 1e-3 for a, b in pairs]):.0%} / {np.mean([a > b + 1e-3 for a, b in pairs]):.0%}"
            lines.append(row_head(method, group, n) + f" {d:.3f} ± {ds:.3f} | {versus} | {r:.2f} ± {rs:.2f} |" + train_cell(group))
    if any(r["task"] == "hurdle" for r in rows):
        labels = [label for label, _ in HURDLE_CELLS]
        lines += [
            "",
            "btc/HalfCheetahHurdle-v0, success rate (the target reached) on the training course and Table 8's variants:",
            f"Ran on {provenance(data, 'hurdle')}.",
            "",
            "| method | seeds | episodes | env steps | skills' training steps | " + " | ".join(labels) + " | train s |",
            "|---|---:|---:|---:|---|" + "---:|" * len(labels) + "---:|",
        ]
        for method, group in groups(rows, "hurdle"):
            n = len(group[0]["cells"]["original"]["returns"])
            cells = [f"{np.mean([s for g in group for s in [g['cells'][c]['success']]]):.2f}" for c in labels]
            lines.append(row_head(method, group, n) + " " + " | ".join(cells) + " |" + train_cell(group))
    if any(r["task"] == "ant_goal" for r in rows):
        lines += [
            "",
            "btc/AntGoal-v0, final distance to the goal (lower is better) and success (within 0.25):",
            f"Ran on {provenance(data, 'ant_goal')}.",
            "",
            "| method | seeds | episodes | env steps | skills' training steps | final distance | success | parameters | train s |",
            "|---|---:|---:|---:|---|---|---:|---:|---:|",
        ]
        for method, group in groups(rows, "ant_goal"):
            d, ds = pooled(group, "ant_goal", "final_distance")
            n = len(group[0]["cells"]["ant_goal"]["returns"])
            success = np.mean([g["cells"]["ant_goal"]["success"] for g in group])
            lines.append(row_head(method, group, n) + f" {d:.2f} ± {ds:.2f} | {success:.2f} | {params_cell(group)} |" + train_cell(group))
    if any(r["task"] == "ant_maze" for r in rows):
        labels = [label for label, _ in MAZE_CELLS]
        lines += [
            "",
            "btc/AntMaze-v0: the training maze's final distance, then normalised final distance (final / the goal's"
            " distance from the start) and success (within 1) on each of Table 7's mazes:",
            f"Ran on {provenance(data, 'ant_maze')}.",
            "",
            "| method | seeds | episodes | env steps | skills' training steps | final distance | "
            + " | ".join(labels)
            + " | parameters | train s |",
            "|---|---:|---:|---:|---|---|" + "---|" * len(labels) + "---:|---:|",
        ]
        for method, group in groups(rows, "ant_maze"):
            d, ds = pooled(group, "original", "final_distance")
            n = len(group[0]["cells"]["original"]["returns"])
            cells = []
            for c in labels:
                nd, nds = pooled(group, c, "normalised_distance")
                cells.append(f"{nd:.2f} ± {nds:.2f} / {np.mean([g['cells'][c]['success'] for g in group]):.2f}")
            lines.append(
                row_head(method, group, n)
                + f" {d:.2f} ± {ds:.2f} | "
                + " | ".join(cells)
                + f" | {params_cell(group)} |"
                + train_cell(group)
            )
    trees = [(r["task"], r["method"], r["seed"], r["tree"]) for r in rows if r.get("tree")]
    if trees:
        lines += ["", "Trees:", ""]
        for task, method, seed, tree in trees:
            lines += [f"    # {task}, {method}, seed {seed}", *[f"    {line}" for line in tree.strip().splitlines()]]
    commands = sorted({r["command"] for r in rows if r.get("command")})
    lines += ["", "Commands (each row records its own):", "", *[f"    {c}" for c in commands]]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--tasks", type=lambda s: s.split(","), default=["pusher", "hurdle"], help="comma-separated: pusher, hurdle, ant_goal, ant_maze"
    )
    ap.add_argument(
        "--methods",
        type=lambda s: s.split(","),
        default=["ours", "ppo"],
        help="comma-separated: ours, greedy, ppo, sac, ppo_skills, paper, hand, zero",
    )
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=EPISODES)
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a synth setting for ours and greedy (repeatable); the rows' method names it: 'ours, log_std = 0.0'",
    )
    ap.add_argument("--out", type=Path, default=None, help="result file; rows are added to it (same task, method and seed replaced)")
    ap.add_argument("--render", type=Path, default=None, help="print the README table of a result file and exit")
    ap.add_argument("--merge", type=Path, action="append", default=[], help="add a result file's rows to --out and exit (repeatable)")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())), end="")
        return
    unknown = (set(args.tasks) - set(TASKS)) | (set(args.methods) - set(RUNNERS))
    if unknown:
        sys.exit(f"unknown task(s) or method(s): {', '.join(sorted(unknown))}")
    settings = dict(setting(text) for text in args.set)
    if settings and set(args.methods) - {"ours", "greedy"}:
        sys.exit("--set applies to the methods ours and greedy only")
    suffix = "".join(f", {k} = {v}" for k, v in sorted(settings.items()))
    data = {"rows": []}
    if args.out and args.out.exists():
        data = json.loads(args.out.read_text())
    if args.merge:
        for other in (json.loads(f.read_text()) for f in args.merge):
            stamped = [{"machine": other["machine"], "date": other["date"], **r} for r in other["rows"]]
            data["rows"] = with_rows(data["rows"], stamped, task_method_seed)
            data.setdefault("machine", other["machine"])
            data.setdefault("date", other["date"])
        if args.out:
            args.out.write_text(json.dumps(data, indent=1) + "\n")
        print(render(data), end="")
        return
    machine, today = f"{cpu()}, Python {platform.python_version()}", datetime.date.today().isoformat()
    data.setdefault("machine", machine)  # the rows' default, for rows from before rows recorded theirs
    data.setdefault("date", today)
    command = "python benchmarks/mujoco.py " + " ".join(argv if argv is not None else sys.argv[1:])
    for task in args.tasks:
        for method in args.methods:
            if (
                (method == "paper" and task != "hurdle")
                or (method == "zero" and task != "pusher")
                or (method == "hand" and task not in ANT)
            ):
                continue
            seeds = [0] if method in ("paper", "zero", "hand") else range(args.first_seed, args.first_seed + args.seeds)
            for seed in seeds:
                row = RUNNERS[method](task, seed, args.episodes, settings)
                row.update(method=row["method"] + suffix, command=command, machine=machine, date=today)
                data["rows"] = with_rows(data["rows"], [row], task_method_seed)
                summary = ", ".join(
                    f"{c}: " + (f"distance {np.mean(v['final_distance']):.3f}" if "final_distance" in v else f"success {v['success']:.2f}")
                    for c, v in row["cells"].items()
                )
                print(f"{task} {method} seed {seed}: {summary} ({row['train_s']:.0f} s train, {row['eval_s']:.0f} s eval)", flush=True)
                if args.out:
                    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data), end="")


if __name__ == "__main__":
    main()
