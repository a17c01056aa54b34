"""Where a search's time goes, and how close training comes to the environment's own speed.

For each example (the classic-control ones by default; ``--tasks`` names others, such as
ant_goal): the raw step rate of its environment (gymnasium's SyncVectorEnv of as many envs
as the search uses, random actions: the physical limit of training on this machine) beside
the search's training rate (environment steps per second of ``btc.synthesize`` with that
example's settings and a 20,000-step search alone), and their ratio.  For each
``--profile`` example (CartPole by default) the same search runs under cProfile and its
time is split into environment steps, acting (the soft policy's forward pass and sampling
while collecting rollouts), learning (PPO's forward passes and losses, backward passes,
Adam steps, gradient clipping) and GAE — from the profile's cumulative times of those
functions — with the skills' networks, where the tree calls skills, counted apart as well.

    python benchmarks/speed.py --out benchmarks/results/speed.json
    python benchmarks/speed.py --tasks ant_goal --profile ant_goal --out benchmarks/results/speed_ant.json
    python benchmarks/speed.py --render benchmarks/results/speed.json
"""

from __future__ import annotations

import argparse
import cProfile
import datetime
import json
import platform
import pstats
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: mujoco itself, not benchmarks/mujoco.py)
import gymnasium as gym
from _machine import cpu  # benchmarks/_machine.py

import btc

ROOT = Path(__file__).resolve().parent.parent
TASKS = ("cartpole", "acrobot", "mountaincar", "mountaincar_continuous", "pendulum")
SEARCH = 20_000
NAMES = {"cartpole": "CartPole", "ant_goal": "Ant (ant_goal.bt)"}  # in the profiles' headings


def raw_rate(env_id: str, envs: int, steps: int) -> float:
    """Environment steps per second of a SyncVectorEnv with random actions."""
    vec = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(envs)])
    vec.reset(seed=0)
    vec.action_space.seed(0)
    actions = [vec.action_space.sample() for _ in range(steps // envs)]
    start = time.perf_counter()
    for a in actions:
        vec.step(a)
    seconds = time.perf_counter() - start
    vec.close()
    return (steps // envs) * envs / seconds


def search_rate(path: Path) -> dict:
    program = btc.load(path)
    result = btc.synthesize(program, search=SEARCH, finetune=0, polish=0, eval_episodes=1)
    search = result.run.search
    return {"steps": search.env_steps, "seconds": search.seconds, "rate": search.env_steps / search.seconds}


# (file name ending, function name) of what the profile splits the search's time into
PARTS = {
    "environment steps": [("sync_vector_env.py", "step")],
    "rollouts (acting and bookkeeping, environment steps excluded)": [("ppo.py", "collect")],
    "backward passes": [("_tensor.py", "backward")],
    "Adam steps": [("optim.py", "adam_step"), ("adam.py", "adam"), ("adam.py", "step")],
    "gradient clipping": [("optim.py", "clip_grad_norm"), ("clip_grad.py", "clip_grad_norm_"), ("clip_grad.py", "_clip_grads_with_norm_")],
    "learning (forward passes, losses; backward, Adam, clipping excluded)": [("ppo.py", "_learn")],
    "GAE": [("ppo.py", "gae")],
}
# counted apart: inside the parts above (acting and learning both run the skills' networks)
SKILLS_PART = ("skill networks (within acting and learning)", [("skills.py", "apply")])


def profile(path: Path) -> dict:
    """An example's search under cProfile: seconds per part, and the whole search's."""
    program = btc.load(path)
    prof = cProfile.Profile()
    start = time.perf_counter()
    prof.enable()
    result = btc.synthesize(program, search=SEARCH, finetune=0, polish=0, eval_episodes=1)
    prof.disable()
    total = time.perf_counter() - start
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]

    def cumulative(keys: list) -> float:
        best = 0.0
        for (file, _, name), (_, _, _, ct, _) in stats.items():
            if any(file.endswith(f) and name == n for f, n in keys):
                best = max(best, ct)  # the outermost of a part's functions (they nest)
        return best

    parts = {name: cumulative(keys) for name, keys in PARTS.items()}
    env = parts["environment steps"]
    parts["rollouts (acting and bookkeeping, environment steps excluded)"] -= env
    inner = sum(parts[k] for k in ("backward passes", "Adam steps", "gradient clipping"))
    parts["learning (forward passes, losses; backward, Adam, clipping excluded)"] -= inner
    skills = cumulative(SKILLS_PART[1])
    return {"search_s": result.run.search.seconds, "profiled_s": total, "parts": parts, **({"skills_s": skills} if skills else {})}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--profile", default="cartpole", help="comma-separated examples to profile")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--render", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())))
        return
    rows = []
    for task in args.tasks.split(","):
        path = ROOT / "examples" / f"{task}.bt"
        program = btc.load(path)
        config = btc.configure(program)
        raw = raw_rate(program.task.env_id, config.envs, 40_000)
        trained = search_rate(path)
        rows.append({"task": task, "env_id": program.task.env_id, "envs": config.envs, "raw_rate": raw, **trained})
        print(f"{task}: raw {raw:,.0f} steps/s, search {trained['rate']:,.0f} steps/s", flush=True)
    data = {
        "machine": cpu(),
        "python": platform.python_version(),
        "date": datetime.date.today().isoformat(),
        "search_steps": SEARCH,
        "rows": rows,
        "profiles": {task: profile(ROOT / "examples" / f"{task}.bt") for task in args.profile.split(",") if task},
    }
    if args.out:
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


def render(data: dict) -> str:
    lines = [
        f"Training speed, {data['machine']}, Python {data['python']}; {data['date']}; a {data['search_steps']:,}-step search with "
        "each example's settings (`python benchmarks/speed.py`).",
        "",
        "| task | environment alone (SyncVectorEnv, random actions) | search (training) | search / environment |",
        "|---|---:|---:|---:|",
    ]
    for r in data["rows"]:
        lines.append(
            f"| {r['env_id']} ({r['envs']} envs) | {r['raw_rate']:,.0f} steps/s | {r['rate']:,.0f} steps/s | {r['rate'] / r['raw_rate']:.1%} |"
        )
    profiles = data.get("profiles") or {"cartpole": data["profile"]}  # results written before --profile had one
    for task, p in profiles.items():
        parts = p["parts"]
        rest = p["profiled_s"] - sum(parts.values())
        lines += [
            "",
            f"Where the {NAMES.get(task, task)} search's time goes (cProfile; {p['profiled_s']:.1f} s under the profiler, whose overhead weighs on "
            "the Python-heavy parts):",
            "",
            "| part | seconds | share |",
            "|---|---:|---:|",
        ]
        for name, seconds in [*sorted(parts.items(), key=lambda kv: -kv[1]), ("the rest (set-up, extraction, evaluation)", rest)]:
            lines.append(f"| {name} | {seconds:.1f} | {seconds / p['profiled_s']:.0%} |")
        if "skills_s" in p:
            lines.append(f"| {SKILLS_PART[0]} | {p['skills_s']:.1f} | {p['skills_s'] / p['profiled_s']:.0%} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
