"""Hard-tree evaluation, many episodes at once against one after another.

``btc.evaluate`` (and ``btc eval``, synthesis's final evaluation and pruning, polishing's
candidates) runs a plain tree's episodes side by side and ticks the tree for all of them
in one batched pass; ``batch=False`` runs the same episodes one after another through the
one-row interpreter.  For each tree: both, in the same run, on the same episodes,
alternating, three times each (the fastest counts: the machine is shared); the scores must
be identical (the script stops otherwise), and the table gives the time of each and their
ratio.  Polishing (``btc.polish`` with and without ``batch``) is timed the same way, once.

The trees: the hand-written CartPole and MiniGrid trees of ``examples/`` (MiniGrid's on
SimpleCrossing S9N1 and on Empty 16×16), and for the other classic-control examples a tree
synthesized here with a short search (``search = 10,000``, no fine-tuning), so that its
episodes last what a real tree's do.

    python benchmarks/evaluation.py --out benchmarks/results/evaluation.json
    python benchmarks/evaluation.py --render benchmarks/results/evaluation.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import tempfile
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: minigrid itself, not benchmarks/minigrid.py)
import gymnasium as gym
from _machine import cpu  # benchmarks/_machine.py

import btc

ROOT = Path(__file__).resolve().parent.parent
# (label, example file, env expression or None, synthesize a tree first?)
CASES = (
    ("CartPole-v1, hand-written tree", "cartpole_hand.bt", None, False),
    ("Acrobot-v1, synthesized", "acrobot.bt", None, True),
    ("MountainCar-v0, synthesized", "mountaincar.bt", None, True),
    ("Pendulum-v1, synthesized", "pendulum.bt", None, True),
    ("MountainCarContinuous-v0, synthesized", "mountaincar_continuous.bt", None, True),
    ("MiniGrid SimpleCrossing S9N1, hand-written tree", "minigrid_hand.bt", None, False),
    ("MiniGrid Empty 16×16, hand-written tree", "minigrid_hand.bt", 'gym("MiniGrid-Empty-5x5-v0", size = 16)', False),
)
SEARCH = 10_000


def tree_for(example: str, synthesize: bool, workdir: Path) -> Path:
    path = ROOT / "examples" / example
    if not synthesize:
        return path
    result = btc.synthesize(path, search=SEARCH, finetune=0, polish=0, eval_episodes=1)
    out = workdir / example.replace(".bt", "")
    result.save(out)
    return out / f"{result.program.task.name}.bt"


# (label, example, polishing steps): polishing's candidates side by side against one by one
POLISH = (
    ("MountainCar-v0", "mountaincar.bt", 60_000),
    ("Pendulum-v1", "pendulum.bt", 60_000),
)


def measure_polish(label: str, path: Path, steps: int) -> dict:
    program = btc.load(path)
    timed, results = {}, {}
    for batch in (False, True):
        start = time.perf_counter()
        results[batch] = btc.polish(program, steps, batch=batch)
        timed[batch] = time.perf_counter() - start
    one, many = results[False], results[True]

    def trace(r):
        return r.env_steps, [(h["step"], h["mean_return"], h["best_return"]) for h in r.history], btc.show(r.program)

    if trace(one) != trace(many):
        raise SystemExit(f"{label}: batched polishing differs from one at a time")
    return {"label": label, "steps": one.env_steps, "generations": len(one.history), "one_s": timed[False], "batch_s": timed[True]}


def measure(label: str, path: Path, env: str | None, episodes: int, repeats: int) -> dict:
    """Both ways, alternating, ``repeats`` times each; the fastest of each (the machine is
    shared: the minimum is the least disturbed run)."""
    program = btc.load(path)
    timed = {False: float("inf"), True: float("inf")}
    scores = {}
    for _ in range(repeats):
        for batch in (False, True):
            start = time.perf_counter()
            scores[batch] = btc.evaluate(program, episodes=episodes, env=env, batch=batch)
            timed[batch] = min(timed[batch], time.perf_counter() - start)
    one, many = scores[False], scores[True]
    if (one.returns, one.lengths) != (many.returns, many.lengths):
        raise SystemExit(f"{label}: the batched evaluation's episodes differ from one-at-a-time's")
    steps = sum(one.lengths)
    return {
        "label": label,
        "episodes": episodes,
        "steps": steps,
        "mean": one.mean,
        "one_s": timed[False],
        "batch_s": timed[True],
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3, help="times each way is run, alternating; the fastest counts")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--render", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())))
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, example, env, synth in CASES:
            path = tree_for(example, synth, Path(tmp))
            row = measure(label, path, env, args.episodes, args.repeats)
            rows.append(row)
            print(f"{label}: one at a time {row['one_s']:.2f} s, batched {row['batch_s']:.2f} s", flush=True)
        polishing = []
        for label, example, steps in POLISH:
            row = measure_polish(label, tree_for(example, True, Path(tmp) / "polish"), steps)
            polishing.append(row)
            print(f"polishing {label}: one at a time {row['one_s']:.2f} s, batched {row['batch_s']:.2f} s", flush=True)
    data = {
        "machine": cpu(),
        "python": platform.python_version(),
        "gymnasium": gym.__version__,
        "date": datetime.date.today().isoformat(),
        "repeats": args.repeats,
        "rows": rows,
        "polishing": polishing,
    }
    if args.out:
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


def render(data: dict) -> str:
    lines = [
        f"Hard-tree evaluation, {data['machine']}, Python {data['python']}; {data['date']}; "
        "`python benchmarks/evaluation.py` (each tree's episodes both ways in the same run, alternating, the fastest of "
        f"{data['repeats']} each; identical scores).",
        "",
        "| tree | episodes | steps | one at a time | batched | speed-up | batched steps/s |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in data["rows"]:
        lines.append(
            f"| {r['label']} | {r['episodes']} | {r['steps']:,} | {r['one_s']:.2f} s | {r['batch_s']:.2f} s | "
            f"{r['one_s'] / r['batch_s']:.1f}× | {r['steps'] / r['batch_s']:,.0f} |"
        )
    lines += [
        "",
        "Polishing (`btc.polish`, the default population of 16 and 3 episodes a candidate, on a tree synthesized as above; "
        "the same generations and the same tree both ways):",
        "",
        "| tree | polishing steps | generations | candidates one at a time | side by side | speed-up |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in data["polishing"]:
        lines.append(
            f"| {r['label']} | {r['steps']:,} | {r['generations']} | {r['one_s']:.1f} s | {r['batch_s']:.1f} s | {r['one_s'] / r['batch_s']:.1f}× |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
