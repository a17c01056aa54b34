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

Cycles (``--cycles``, into the same result file beside the rows already there): a MiniGrid
episode of a memoryless tree that comes back to a whole state it was in is played out
without the simulator (runtime/cycles.py).  Timed with and without (``btc.evaluate(...,
cycles=False)``), batched both ways, on the trees of docs/minigrid.md: seed 0's
synthesized Crossing tree, which turns in place wherever it stands, and the hand-written
one, which never loops (what watching costs).

    python benchmarks/evaluation.py --out benchmarks/results/evaluation.json
    python benchmarks/evaluation.py --cycles --out benchmarks/results/evaluation.json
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


# Crossing seed 0's tree of docs/minigrid.md (synthesized 2026-12-20 at bfa58a1): it turns right
# wherever it stands, for the whole of every episode.
SPINNER = """
tree spinner {
    fallback {
        seq {
            affine(x, w = [0.11, -0.05, -0.03, 0.02, -0.09, 0.18, 0.24, 0.21, -0.26, -0.19], b = -0.14)
            fallback {
                affine(x, w = [-0.09, -0.09, -0.34, -0.02, -0.14, 0.06, 0.08, 0.10, -0.17, 0.0019], b = -0.16)
                constant(a = [0, 1, 0])
            }
        }
        constant(a = [0, 1, 0])
    }
}
"""
N21S9 = 'gym("MiniGrid-SimpleCrossingS9N1-v0", size = 21, num_crossings = 9)'
# (label, tree: "spinner" or the hand-written file's, env expression, episodes, repeats: the
# fastest counts, for the row whose two times differ only by what watching costs)
CYCLE_CASES = (
    ("Crossing N9S1, the synthesized tree that turns in place", "spinner", None, 200, 1),
    ("Crossing N21S9, the synthesized tree that turns in place", "spinner", N21S9, 200, 1),
    ("Empty 100×100, the synthesized tree that turns in place", "spinner", 'gym("MiniGrid-Empty-5x5-v0", size = 100)', 20, 1),
    ("Crossing N21S9, the hand-written tree (never loops)", "minigrid_hand", N21S9, 200, 3),
)


def measure_cycles(label: str, path: Path, tree: str, env: str | None, episodes: int, repeats: int) -> dict:
    program = btc.load(path)
    timed, scores = {False: float("inf"), True: float("inf")}, {}
    for _ in range(repeats):
        for cycles in (False, True):
            start = time.perf_counter()
            scores[cycles] = btc.evaluate(program, tree=tree, episodes=episodes, env=env, cycles=cycles)
            timed[cycles] = min(timed[cycles], time.perf_counter() - start)
    full, short = scores[False], scores[True]
    if (full.returns, full.lengths, full.success_rate) != (short.returns, short.lengths, short.success_rate):
        raise SystemExit(f"{label}: the played-out episodes differ from the simulated ones")
    return {
        "label": label,
        "episodes": episodes,
        "length": full.mean_length,
        "steps": full.steps,
        "simulated": short.steps,
        "mean": short.mean,
        "full_s": timed[False],
        "cycles_s": timed[True],
    }


def cycles_rows(workdir: Path) -> list:
    path = workdir / "crossing_trees.bt"
    path.write_text((ROOT / "examples" / "minigrid_hand.bt").read_text(encoding="utf-8") + SPINNER, encoding="utf-8")
    rows = []
    for label, tree, env, episodes, repeats in CYCLE_CASES:
        row = measure_cycles(label, path, tree, env, episodes, repeats)
        rows.append(row)
        print(f"{label}: every step {row['full_s']:.2f} s, cycles played out {row['cycles_s']:.2f} s", flush=True)
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3, help="times each way is run, alternating; the fastest counts")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--render", type=Path, default=None)
    ap.add_argument("--cycles", action="store_true", help="time the cycles' play-out only, into --out beside its other rows")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())))
        return
    if args.cycles:
        data = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
        with tempfile.TemporaryDirectory() as tmp:
            rows = cycles_rows(Path(tmp))
        data["cycles"] = {"machine": cpu(), "python": platform.python_version(), "date": datetime.date.today().isoformat(), "rows": rows}
        if args.out:
            args.out.write_text(json.dumps(data, indent=1) + "\n")
        print(render_cycles(data["cycles"]))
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
    parts = []
    if "rows" in data:
        parts.append(render_batching(data))
    if "cycles" in data:
        parts.append(render_cycles(data["cycles"]))
    return "\n\n".join(parts)


def render_batching(data: dict) -> str:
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


def render_cycles(c: dict) -> str:
    lines = [
        f"Cycles played out, {c['machine']}, Python {c['python']}; {c['date']}; `python benchmarks/evaluation.py --cycles` "
        "(batched both ways; once each, the last row the fastest of 3; identical returns, lengths and successes).",
        "",
        "| tree and instance | episodes | mean length | steps, every one simulated | steps simulated | every step | cycles played out | speed-up |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in c["rows"]:
        lines.append(
            f"| {r['label']} | {r['episodes']} | {r['length']:,.0f} | {r['steps']:,} | {r['simulated']:,} | "
            f"{r['full_s']:.2f} s | {r['cycles_s']:.2f} s | {r['full_s'] / r['cycles_s']:.1f}× |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
