"""The paper's MiniGrid generalisation table (Table 3), measured here: a tree is
synthesized on the small instance only (Empty 5×5 with random starts,
examples/minigrid_empty.bt; SimpleCrossing N9S1, examples/minigrid_crossing.bt) and the same
tree, unchanged, is scored on every cell: Empty 5×5 … 100×100, Crossing N9S1 … N21S9 and
LavaCrossing N9S1 … N11S5 (zero-shot, with the Crossing tree).  The hand-written tree of
examples/minigrid_hand.bt is scored on the same cells as a check of what the inputs allow,
and ``--methods optimum`` finds the ceiling: the best return any policy over left, right and
forward can reach from each episode's start (breadth-first search over cell and heading).
``--methods ppo,ppo_abs`` trains the paper's baselines with stable-baselines3 on the same
training instance for the example's step budget: PPO on the raw 7×7×3 view (minigrid's
``ImgObsWrapper`` and its docs' CNN) and PPO on the tree's own input vector
(``btc.input_vector``), SB3's defaults otherwise, then scores them on the same cells.

Every cell is scored by ``btc.evaluate(tree, env='gym(...)')``: episode i starts from
``reset(seed=i)``; mean ± std of the return and the success rate (the fraction of episodes
that reached the goal, i.e. return > 0: lava also ends an episode, with 0).  Empty cells
use random starts (``agent_start_pos = none``, as training does; the paper's ± spread at
5×5 implies them), and also the registered fixed start ((1, 1) facing east).

    python benchmarks/minigrid.py --seeds 3 --out benchmarks/results/minigrid.json
    python benchmarks/minigrid.py --seeds 1 --episodes 100 --cell-seconds 120 --out benchmarks/results/minigrid.json
    OMP_NUM_THREADS=1 python benchmarks/minigrid.py --methods ppo,ppo_abs --episodes 100 --cell-seconds 60 --out /tmp/ppo.json
    python benchmarks/minigrid.py --merge /tmp/ppo.json --out benchmarks/results/minigrid.json
    python benchmarks/minigrid.py --render benchmarks/results/minigrid.json

``--cells`` limits the cells (comma-separated labels such as ``empty-16,crossing-N9S2``, or a
family: ``empty``, ``crossing``, ``lava``); ``--cell-seconds`` stops a cell's evaluation
after that long (in chunks of 1, 1, 2, 4, 8, then 10 episodes; the JSON records how many ran), for 100×100
and the larger crossings where a failing tree walks 4·size² steps per episode.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: minigrid itself, not this file)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py

import btc

ROOT = Path(__file__).resolve().parent.parent
EPISODES = 1000
CHUNK = 10
HAND = ROOT / "examples" / "minigrid_hand.bt"
EXAMPLES = {"empty": ROOT / "examples" / "minigrid_empty.bt", "crossing": ROOT / "examples" / "minigrid_crossing.bt"}


@dataclass(frozen=True)
class Cell:
    label: str  # e.g. "empty-16"
    task: str  # the table's row group
    instance: str  # the table's column
    tree: str  # which trained tree runs here: "empty" or "crossing"
    env_id: str
    kwargs: tuple  # ((keyword, value), ...) given to gym.make
    paper: tuple | None  # (ours, PPO, PPO-abs): each (mean, std, success rate)

    @property
    def env(self) -> str:
        """The env expression given to btc.evaluate: ``gym("ID", size = 16)``."""
        args = "".join(f", {k} = {'none' if v is None else v}" for k, v in self.kwargs)
        return f'gym("{self.env_id}"{args})'


def empty(size: int, random_start: bool = True) -> tuple:
    return ("MiniGrid-Empty-5x5-v0", (("size", size),) + ((("agent_start_pos", None),) if random_start else ()))


# The paper's Table 3 ("Table 3: Performance and success rate (in parentheses) comparison
# for generalization.", ../shared/design/paper.txt line 192; rows at lines 178-190), columns
# Ours, PPO, PPO-abs: mean ± std (success rate), copied as printed.
P = {
    "empty-5": ((0.94, 0.03, 1.000), (0.81, 0.18, 0.992), (0.75, 0.23, 0.974)),
    "empty-6": ((0.95, 0.03, 1.000), (0.68, 0.30, 0.911), (0.71, 0.26, 0.953)),
    "empty-8": ((0.94, 0.03, 1.000), (0.42, 0.31, 0.750), (0.56, 0.26, 0.895)),
    "empty-16": ((0.96, 0.02, 1.000), (0.23, 0.29, 0.468), (0.66, 0.18, 0.975)),
    "empty-100": ((0.99, 0.01, 1.000), (0.16, 0.28, 0.310), (0.97, 0.01, 1.000)),
    "crossing-N9S1": ((0.85, 0.11, 0.916), (0.39, 0.34, 0.631), (0.40, 0.36, 0.597)),
    "crossing-N9S2": ((0.74, 0.23, 0.870), (0.26, 0.32, 0.467), (0.36, 0.36, 0.559)),
    "crossing-N9S3": ((0.76, 0.26, 0.907), (0.25, 0.31, 0.453), (0.39, 0.35, 0.618)),
    "crossing-N11S5": ((0.74, 0.34, 0.841), (0.14, 0.24, 0.313), (0.46, 0.34, 0.727)),
    "crossing-N21S9": ((0.46, 0.47, 0.479), (0.03, 0.10, 0.078), (0.12, 0.22, 0.317)),
    "lava-N9S1": ((0.68, 0.31, 0.757), (0.02, 0.12, 0.022), (0.11, 0.29, 0.139)),
    "lava-N9S2": ((0.63, 0.40, 0.702), (0.00, 0.04, 0.002), (0.04, 0.17, 0.045)),
    "lava-N9S3": ((0.68, 0.39, 0.743), (0.00, 0.06, 0.005), (0.03, 0.15, 0.038)),
    "lava-N11S5": ((0.69, 0.39, 0.748), (0.00, 0.00, 0.000), (0.01, 0.09, 0.011)),
}

CELLS = [
    *[Cell(f"empty-{n}", "Empty", f"{n}×{n}", "empty", *empty(n), P[f"empty-{n}"]) for n in (5, 6, 8, 16, 100)],
    *[Cell(f"empty-fixed-{n}", "Empty, fixed start", f"{n}×{n}", "empty", *empty(n, False), None) for n in (5, 6, 8, 16, 100)],
    *[
        Cell(f"crossing-N{s}S{k}", "Crossing", f"N{s}S{k}", "crossing", f"MiniGrid-SimpleCrossingS{s}N{k}-v0", (), P[f"crossing-N{s}S{k}"])
        for s, k in ((9, 1), (9, 2), (9, 3), (11, 5))
    ],
    Cell(
        "crossing-N21S9",
        "Crossing",
        "N21S9",
        "crossing",
        "MiniGrid-SimpleCrossingS9N1-v0",
        (("size", 21), ("num_crossings", 9)),
        P["crossing-N21S9"],
    ),
    *[
        Cell(f"lava-N{s}S{k}", "LavaCrossing", f"N{s}S{k}", "crossing", f"MiniGrid-LavaCrossingS{s}N{k}-v0", (), P[f"lava-N{s}S{k}"])
        for s, k in ((9, 1), (9, 2), (9, 3), (11, 5))
    ],
]
TRAINED_ON = {"empty": "empty-5", "crossing": "crossing-N9S1"}  # the instance each tree is trained on


def select(cells: list | None) -> list:
    if not cells:
        return CELLS
    chosen = [c for c in CELLS if c.label in cells or c.tree in cells or c.label.split("-")[0] in cells]
    unknown = [name for name in cells if not any(name in (c.label, c.tree, c.label.split("-")[0]) for c in CELLS)]
    if unknown:
        sys.exit(f"unknown cell(s): {', '.join(unknown)}; cells are {', '.join(c.label for c in CELLS)}")
    return chosen


def score_cell(tree, cell: Cell, episodes: int, seconds: float | None, run=None) -> dict:
    """``episodes`` episodes of ``cell`` (fewer, in whole chunks, once ``seconds`` ran out).
    ``run(n, seed)`` plays episodes ``seed … seed + n − 1`` and returns their (returns,
    lengths); default: ``btc.evaluate`` of ``tree``."""
    returns: list = []
    lengths: list = []
    start = time.perf_counter()
    while len(returns) < episodes:
        n = min(CHUNK, episodes - len(returns), max(1, len(returns)))  # 1, 1, 2, 4, 8, 10, …: a slow cell stops early
        if run is None:
            score = btc.evaluate(tree, episodes=n, seed=len(returns), env=cell.env)
            got = score.returns, score.lengths
        else:
            got = run(n, len(returns))
        returns += [float(r) for r in got[0]]
        lengths += [int(x) for x in got[1]]
        if seconds is not None and time.perf_counter() - start > seconds:
            break
    r = np.array(returns)
    return dict(
        cell=cell.label,
        env=cell.env,
        mean=float(r.mean()),
        std=float(r.std()),
        success=float((r > 0).mean()),
        episodes=len(returns),
        mean_length=float(np.mean(lengths)),
        eval_s=round(time.perf_counter() - start, 2),
        returns=[round(x, 4) for x in returns],
    )


def optimal_return(cell: Cell, seed: int) -> float:
    """The best return any policy over left, right and forward can reach from
    ``reset(seed=seed)`` of the cell's environment: a breadth-first search over (cell,
    heading) from the start, walls and lava closed, to the nearest goal; minigrid's reward
    ``1 − 0.9 · steps / max_steps`` for the fewest steps, 0 where the goal cannot be
    reached within ``max_steps``.  The table's ceiling."""
    from collections import deque

    import gymnasium as gym
    from minigrid.core.constants import DIR_TO_VEC

    env = gym.make(cell.env_id, **dict(cell.kwargs))
    env.reset(seed=seed)
    u = env.unwrapped
    start = (int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir))
    steps = {start: 0}
    queue = deque([start])
    while queue:
        x, y, d = state = queue.popleft()
        if steps[state] >= u.max_steps:
            break
        dx, dy = DIR_TO_VEC[d]
        ahead = u.grid.get(x + dx, y + dy)
        if ahead is not None and ahead.type == "goal":
            env.close()
            return 1 - 0.9 * (steps[state] + 1) / u.max_steps
        moves = [(x, y, (d - 1) % 4), (x, y, (d + 1) % 4)]
        if ahead is None or (ahead.can_overlap() and ahead.type != "lava"):
            moves.append((x + int(dx), y + int(dy), d))
        for nxt in moves:
            if nxt not in steps:
                steps[nxt] = steps[state] + 1
                queue.append(nxt)
    env.close()
    return 0.0


def score_optimum(cell: Cell, episodes: int) -> dict:
    returns = [optimal_return(cell, seed) for seed in range(episodes)]
    return dict(mean=float(np.mean(returns)), episodes=len(returns))


def train(family: str, seed: int, settings: dict) -> dict:
    start = time.perf_counter()
    result = btc.synthesize(EXAMPLES[family], seed=seed, **settings)
    wall = time.perf_counter() - start
    score = result.score
    return dict(
        result=result,
        row=dict(
            method="ours",
            tree=family,
            seed=seed,
            settings=settings,
            budget=result.config.total_steps,
            env_steps=result.env_steps,
            train_s=round(wall, 2),  # btc.synthesize's wall time, its final evaluation included
            train_score=None if score is None else dict(mean=score.mean, std=score.std, episodes=score.episodes),
            nodes=result.tree.n_nodes,
            shown=btc.show(result),
            cells={},
        ),
    )


# ---- the baselines: SB3 PPO on the raw view, and on the tree's own inputs -------------------
#
# ``ppo``: minigrid's image wrapper (``ImgObsWrapper``: the 7×7×3 egocentric view of
# (object, colour, state)) and the small CNN of minigrid's SB3 training docs
# (docs/content/training.md, "MinigridFeaturesExtractor", features_dim = 128), under
# ``CnnPolicy``.  ``ppo_abs``: ``MlpPolicy`` on the input vector the example's tree reads
# (``btc.input_vector``: the six predicates and the one-hot heading).  Both act through the
# task's own action subset (left, right, forward), train on the example's training instance
# (its env line) for its synth block's total steps, and are otherwise SB3's PPO defaults
# (n_steps 2048, batch 64, 10 epochs, lr 3e-4, γ 0.99, GAE 0.95, clip 0.2, one env).  They
# are scored like the trees: episode i from reset(seed = i), the greedy (deterministic) action.
BASELINES = {
    "ppo": "SB3 PPO, CnnPolicy with minigrid's docs CNN (features_dim 128) on ImgObsWrapper's 7×7×3 view",
    "ppo_abs": "SB3 PPO, MlpPolicy on btc.input_vector of the example's task (its tree's inputs)",
}


def features_extractor():
    """minigrid's docs CNN for SB3 (three 2×2 convolutions, 16/32/64 channels, then a
    linear layer to ``features_dim``), written here (imports torch and SB3 lazily)."""
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from torch import nn

    class MinigridFeaturesExtractor(BaseFeaturesExtractor):
        def __init__(self, observation_space, features_dim: int = 512, normalized_image: bool = False) -> None:
            super().__init__(observation_space, features_dim)
            channels = observation_space.shape[0]  # SB3 hands the image channel-first
            self.cnn = nn.Sequential(
                nn.Conv2d(channels, 16, (2, 2)),
                nn.ReLU(),
                nn.Conv2d(16, 32, (2, 2)),
                nn.ReLU(),
                nn.Conv2d(32, 64, (2, 2)),
                nn.ReLU(),
                nn.Flatten(),
            )
            with torch.no_grad():
                n_flatten = self.cnn(torch.as_tensor(observation_space.sample()[None]).float()).shape[1]
            self.linear = nn.Sequential(nn.Linear(n_flatten, features_dim), nn.ReLU())

        def forward(self, observations):
            return self.linear(self.cnn(observations))

    return MinigridFeaturesExtractor


def baseline_env(method: str, program, env_id: str, kwargs: dict):
    """``env_id`` (with ``kwargs``) as the baseline ``method`` sees it: the task's action
    subset, and the raw view (``ppo``) or the tree's input vector (``ppo_abs``)."""
    import gymnasium as gym
    from minigrid.wrappers import ImgObsWrapper

    env_actions = tuple(program.task.action.env_actions)

    class TaskActions(gym.ActionWrapper):
        """Action i is the environment's ``env_actions[i]`` (left, right, forward)."""

        def __init__(self, env):
            super().__init__(env)
            self.action_space = gym.spaces.Discrete(len(env_actions))

        def action(self, action):
            return env_actions[int(action)]

    class TaskInputs(gym.ObservationWrapper):
        """The observation is what the tree reads: ``btc.input_vector(program, obs)``."""

        def __init__(self, env):
            super().__init__(env)
            n = len(btc.input_vector(program, env.observation_space.sample()))
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)

        def observation(self, observation):
            return btc.input_vector(program, observation).astype(np.float32)

    env = TaskActions(gym.make(env_id, **kwargs))
    return ImgObsWrapper(env) if method == "ppo" else TaskInputs(env)


def train_baseline(method: str, family: str, seed: int, steps: int | None = None, **ppo: object) -> dict:
    """SB3 PPO (``method`` ``ppo`` or ``ppo_abs``) trained on the example's training
    instance for ``steps`` environment steps (default: the example's synth budget,
    ``search + finetune + polish``); ``ppo`` overrides SB3's defaults (the tests' tiny
    runs only).  Returns the model and the result row."""
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO

    program = btc.load(EXAMPLES[family])
    assert program.task is not None
    budget = program.synth.total_steps if steps is None else steps
    env = baseline_env(method, program, program.task.env_id, dict(program.task.env_kwargs))
    if method == "ppo":
        policy = "CnnPolicy"
        ppo = {
            "policy_kwargs": dict(features_extractor_class=features_extractor(), features_extractor_kwargs=dict(features_dim=128)),
            **ppo,
        }
    else:
        policy = "MlpPolicy"
    start = time.perf_counter()
    model = PPO(policy, env, seed=seed, device="cpu", verbose=0, **ppo)  # type: ignore[arg-type]
    model.learn(total_timesteps=budget)
    wall = time.perf_counter() - start
    recent = [float(e["r"]) for e in model.ep_info_buffer]
    env.close()
    settings = {k: v for k, v in ppo.items() if k != "policy_kwargs"}
    return dict(
        model=model,
        program=program,
        row=dict(
            method=method,
            tree=family,
            seed=seed,
            baseline=BASELINES[method],
            policy=policy,
            settings=settings,  # SB3 PPO's defaults, but for these
            train_env=f"{program.task.env_id} {dict(program.task.env_kwargs)}",
            budget=budget,
            env_steps=int(model.num_timesteps),  # SB3 collects whole rollouts of n_steps: up to n_steps − 1 past the budget
            train_s=round(wall, 2),  # PPO(...) and model.learn's wall time
            train_return=dict(mean=float(np.mean(recent)), episodes=len(recent)) if recent else None,  # SB3's last ≤ 100 training episodes
            sb3=stable_baselines3.__version__,
            torch=torch.__version__,
            torch_threads=torch.get_num_threads(),
            machine=f"{cpu()}, Python {platform.python_version()}",
            date=datetime.date.today().isoformat(),
            commit=commit(),
            cells={},
        ),
    )


def baseline_runner(model, method: str, program, cell: Cell, loops: bool = True):
    """``run(n, seed)`` for :func:`score_cell`: episodes ``seed … seed + n − 1`` of ``cell``
    (each from ``reset(seed = i)``, its own environment), played in lock step so that one
    batched forward pass picks every running episode's greedy action.

    With ``loops``, an episode whose agent comes back to a cell and heading it stood at
    before is ended there with what playing it out gives, return 0 and ``max_steps``
    steps: the grids are static and the greedy policy a function of the view, which the
    cell and heading determine, so from a repeated state it repeats the same steps until
    the time limit (a test compares both ways)."""

    def run(n: int, seed: int) -> tuple:
        envs = [baseline_env(method, program, cell.env_id, dict(cell.kwargs)) for _ in range(n)]
        obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]

        def state(i: int) -> tuple:
            u = envs[i].unwrapped
            return int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir)

        seen = [{state(i)} for i in range(n)]
        returns, lengths = [0.0] * n, [0] * n
        live = list(range(n))
        while live:
            actions, _ = model.predict(np.stack([obs[i] for i in live]), deterministic=True)
            still = []
            for i, action in zip(live, actions):
                obs[i], reward, terminated, truncated, _ = envs[i].step(int(action))
                returns[i] += float(reward)
                lengths[i] += 1
                if terminated or truncated:
                    continue
                if loops:
                    now = state(i)
                    if now in seen[i]:  # a loop: no reward before the time limit
                        lengths[i] = int(envs[i].unwrapped.max_steps)
                        continue
                    seen[i].add(now)
                still.append(i)
            live = still
        for env in envs:
            env.close()
        return returns, lengths

    return run


def fmt(mean: float, std: float, success: float) -> str:
    return f"{mean:.2f} ± {std:.2f} ({success:.3f})"


def pooled(rows: list, label: str) -> tuple | None:
    scored = [row["cells"][label] for row in rows if label in row["cells"]]
    if not scored:
        return None
    r = np.array([x for s in scored for x in s["returns"]])
    return float(r.mean()), float(r.std()), float((r > 0).mean()), len(r), len(scored)


def render(data: dict, trees: bool = True) -> str:
    """The markdown table of a result file; with ``trees``, the trees and commands after it."""
    rows = data["rows"]
    ours = [r for r in rows if r["method"] == "ours"]
    hand = [r for r in rows if r["method"] == "hand"]
    base = {m: [r for r in rows if r["method"] == m] for m in BASELINES}
    optimum = data.get("optimum", {})
    trained = [r for m in BASELINES for r in base[m]]
    versions = sorted({(r["sb3"], r["torch"], r["date"], r.get("commit") or "") for r in trained})
    lines = [
        "MiniGrid generalisation (the paper's Table 3)"
        + (f", {data['machine']}; {data['date']}" if data.get("machine") else "")  # the trees' rows' (a baseline-only file has none)
        + (f", btc at {data['commit']}" if data.get("commit") else "")
        + "".join(
            f"; PPO and PPO-abs: stable-baselines3 {sb3}, torch {torch}, {date}" + (f", btc at {at}" if at else "")
            for sb3, torch, date, at in versions
        )
        + ". "
        "Mean return ± std (success rate); ours and the PPO columns pooled over their seeds' episodes "
        "(PPO's episodes (seeds) after the semicolon); "
        "each tree or policy trained on the instance marked * only, then run unchanged on every cell; "
        "the optimum is the best return any policy over left/right/forward reaches, found by breadth-first search, "
        "on episodes 0, 1, … of each cell; "
        "the paper's columns copied from its Table 3.",
        "",
        "| task | instance | ours (synthesized) | episodes (seeds) | hand-written tree | optimum (BFS) | PPO (here) | PPO-abs (here) "
        "| paper: ours | paper: PPO | paper: PPO-abs |",
        "|---|---|---|---:|---|---:|---|---|---|---|---|",
    ]

    def baseline(method: str, label: str) -> str:
        got = pooled(base[method], label)
        return f"{fmt(*got[:3])}; {got[3]:,} ({got[4]})" if got else ""

    for cell in CELLS:
        mine, theirs = pooled([r for r in ours], cell.label), pooled(hand, cell.label)
        if mine is None and theirs is None and not any(pooled(base[m], cell.label) for m in BASELINES):
            continue
        star = "*" if TRAINED_ON.get(cell.tree) == cell.label else ""
        paper = [fmt(*p) for p in cell.paper] if cell.paper else ["", "", ""]
        lines.append(
            "| "
            + " | ".join(
                [
                    cell.task,
                    cell.instance + star,
                    fmt(*mine[:3]) if mine else "",
                    f"{mine[3]:,} ({mine[4]})" if mine else "",
                    fmt(*theirs[:3]) if theirs else "",
                    f"{optimum[cell.label]['mean']:.3f}" if cell.label in optimum else "",
                    *[baseline(m, cell.label) for m in BASELINES],
                    *paper,
                ]
            )
            + " |"
        )
    if not trees:
        return "\n".join(lines) + "\n"
    if ours:
        lines += ["", "The trees (training environment steps; wall time of `btc.synthesize`, its final evaluation included):", ""]
    for r in sorted(ours, key=lambda r: (list(EXAMPLES).index(r["tree"]), r["seed"])):
        lines.append(f"- {r['tree']}, seed {r['seed']}: {r['env_steps']:,} steps, {r['train_s']:.0f} s, {r['nodes']} nodes")
        if r.get("shown"):
            lines += ["", "  ```", *[f"  {line}" for line in r["shown"].rstrip("\n").split("\n")], "  ```", ""]
    if trained:
        lines += [
            "",
            "The baselines (SB3 PPO, its defaults; training environment steps, wall time of `PPO(...)` and `learn`, "
            "mean return of SB3's last training episodes):",
            "",
        ]
        for r in sorted(trained, key=lambda r: (list(BASELINES).index(r["method"]), list(EXAMPLES).index(r["tree"]), r["seed"])):
            ret = r.get("train_return")
            lines.append(
                f"- {r['method']}, {r['tree']}, seed {r['seed']}: {r['env_steps']:,} steps (budget {r['budget']:,}), {r['train_s']:.0f} s"
                + (f", training return {ret['mean']:.2f}" if ret else "")
            )
    commands = sorted({r["command"] for r in [*rows, *optimum.values()] if r.get("command")})
    lines += ["", "Commands (each row records its own):", "", *[f"    {c}" for c in commands]]
    return "\n".join(lines) + "\n"


def commit() -> str | None:
    """The checkout's commit, "+dirty" when the training code has uncommitted changes."""
    import subprocess

    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "runtime", "compiler", "btc"], cwd=ROOT, capture_output=True, text=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty.strip() else "")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=EPISODES, help=f"episodes per cell (default {EPISODES})")
    ap.add_argument("--cells", type=lambda s: s.split(","), default=None, help="comma-separated cell labels or families (default: all)")
    ap.add_argument("--cell-seconds", type=float, default=None, help="stop a cell's evaluation after this many seconds")
    ap.add_argument(
        "--methods",
        type=lambda s: s.split(","),
        default=["ours", "hand", "optimum"],
        help="ours (synthesized), hand (examples/minigrid_hand.bt), optimum (breadth-first search: the ceiling), "
        "ppo (SB3 PPO on the raw 7×7×3 view), ppo_abs (SB3 PPO on the tree's input vector); default: ours,hand,optimum",
    )
    ap.add_argument("--search", type=int, default=None, help="search steps (default: the example file's)")
    ap.add_argument("--finetune", type=int, default=None, help="fine-tuning steps (default: the example file's)")
    ap.add_argument(
        "--train-episodes",
        type=int,
        default=None,
        help="episodes of the synthesis's own final evaluation and pruning (default: the library's)",
    )
    ap.add_argument(
        "--set", dest="sets", action="append", default=[], metavar="KEY=VALUE", help="a synth setting for our runs (repeatable)"
    )
    ap.add_argument("--out", type=Path, default=None, help="result file; rows are added to it (same method, tree and seed replaced)")
    ap.add_argument(
        "--merge",
        type=Path,
        action="append",
        default=[],
        help="add this result file's rows to --out (same method, tree and seed replaced), and run nothing",
    )
    ap.add_argument("--render", type=Path, default=None, help="print the markdown table of a result file and exit")
    ap.add_argument("--table-only", action="store_true", help="with --render: the table alone, without the trees (the README's)")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text()), trees=not args.table_only), end="")
        return
    data: dict = {"rows": []}
    if args.out and args.out.exists():
        data = json.loads(args.out.read_text())
    unknown = set(args.methods) - {"ours", "hand", "optimum", *BASELINES}
    if unknown:
        sys.exit(f"unknown method(s): {', '.join(sorted(unknown))}")
    if args.merge:
        if not args.out:
            sys.exit("--merge adds rows to the --out file: give --out")
        for path in args.merge:
            other = json.loads(path.read_text())
            for row in other["rows"]:
                key = (row["method"], row["tree"], row["seed"])
                data["rows"] = [r for r in data["rows"] if (r["method"], r["tree"], r["seed"]) != key] + [row]
            if any(r["method"] in ("ours", "hand") for r in other["rows"]):  # the caption's fields are the trees' rows'
                data.update({k: other[k] for k in ("machine", "date", "commit")})
        args.out.write_text(json.dumps(data, indent=1) + "\n")
        print(render(data), end="")
        return
    if {"ours", "hand"} & set(args.methods):  # the caption's machine, date and commit are the trees' rows' (a baseline row records its own)
        data.update(machine=f"{cpu()}, Python {platform.python_version()}", date=datetime.date.today().isoformat(), commit=commit())
    command = "python benchmarks/minigrid.py " + " ".join(argv if argv is not None else sys.argv[1:])
    cells = select(args.cells)
    settings: dict = {k: float(v) for k, v in (item.split("=", 1) for item in args.sets)}
    settings = {k: int(v) if v.is_integer() else v for k, v in settings.items()}
    given = (("search", args.search), ("finetune", args.finetune), ("eval_episodes", args.train_episodes))
    settings.update({k: v for k, v in given if v is not None})

    def save(row: dict) -> None:
        key = (row["method"], row["tree"], row["seed"])
        data["rows"] = [r for r in data["rows"] if (r["method"], r["tree"], r["seed"]) != key] + [row]
        if args.out:
            args.out.write_text(json.dumps(data, indent=1) + "\n")

    def run_cells(tree, row: dict, family: str | None, runner=None) -> None:
        for cell in cells:
            if family is not None and cell.tree != family:
                continue
            run = None if runner is None else runner(cell)
            row["cells"][cell.label] = s = score_cell(tree, cell, args.episodes, args.cell_seconds, run)
            print(
                f"  {row['method']} {cell.label}: {fmt(s['mean'], s['std'], s['success'])} over {s['episodes']} episodes ({s['eval_s']:.0f} s)",
                flush=True,
            )
            save(row)

    if "optimum" in args.methods:
        optimum = data.setdefault("optimum", {})
        for cell in cells:
            optimum[cell.label] = {**score_optimum(cell, args.episodes), "command": command}
            print(f"  optimum {cell.label}: {optimum[cell.label]['mean']:.3f} over {args.episodes} episodes", flush=True)
            if args.out:
                args.out.write_text(json.dumps(data, indent=1) + "\n")
    if "hand" in args.methods:
        row = dict(method="hand", tree="hand", seed=0, file=str(HAND.relative_to(ROOT)), shown=btc.show(HAND), cells={}, command=command)
        old = next((r for r in data["rows"] if r["method"] == "hand"), None)
        row["cells"] = dict(old["cells"]) if old else {}
        run_cells(HAND, row, None)
    if "ours" in args.methods:
        for family in EXAMPLES:
            if not any(c.tree == family for c in cells):
                continue
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                trained = train(family, seed, settings)
                row = trained["row"]
                row["command"] = command
                print(f"{family} seed {seed}: {row['env_steps']:,} steps in {row['train_s']:.0f} s\n{row['shown']}", flush=True)
                save(row)
                run_cells(trained["result"], row, family)
    for method in [m for m in BASELINES if m in args.methods]:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for family in EXAMPLES:
                if not any(c.tree == family for c in cells):
                    continue
                trained = train_baseline(method, family, seed)
                row = trained["row"]
                row["command"] = command
                print(f"{method} {family} seed {seed}: {row['env_steps']:,} steps in {row['train_s']:.0f} s", flush=True)
                save(row)
                model, program = trained["model"], trained["program"]
                run_cells(None, row, family, lambda cell: baseline_runner(model, method, program, cell))  # noqa: B023
    print(render(data), end="")


if __name__ == "__main__":
    main()
