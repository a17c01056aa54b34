"""``btc sweep`` against running the same syntheses one after another: 8 seeds of CartPole
and of Acrobot, on the local process pool and on a local Ray (Tune trials of one CPU),
wall time of each beside the sequential loop's, all three in the same run on the same
machine.

The sequential baseline is what a user's loop does: ``btc.synthesize`` and ``.save`` for
each seed in turn, in one process.  The sweeps start a fresh interpreter (pool) or a Ray
worker per trial, so their times include that start-up; Ray's include starting the local
Ray itself.  The trees are the same in all three (a sweep's trial is the ``btc synth`` run
of its seed and settings): the benchmark checks it.

By default each synthesis runs with its example's settings but smaller budgets (search
20,000, fine-tuning 5,000: about 15 s each here), which keeps the run near ten minutes on
2 cores; ``--full`` uses the examples' own budgets.

    pip install -e '.[ray]'
    python benchmarks/sweep.py                      # CartPole and Acrobot, 8 seeds, pool and Ray
    python benchmarks/sweep.py --render benchmarks/results/sweep.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import tempfile
import time
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
from _machine import cpu  # benchmarks/_machine.py

import btc

ROOT = Path(__file__).resolve().parent.parent
TASKS = ("cartpole", "acrobot")
REDUCED = {"search": 20_000, "finetune": 5_000}


def sequential(path: Path, seeds: list, settings: dict, out: Path) -> tuple[float, list]:
    start = time.time()
    trees = []
    for seed in seeds:
        result = btc.synthesize(path, seed=seed, **settings)
        result.save(out / f"seed={seed}", force=True)
        trees.append(btc.show(result))
    return time.time() - start, trees


def swept(path: Path, seeds: list, settings: dict, out: Path, ray: str | None) -> tuple[float, list]:
    start = time.time()
    result = btc.sweep(path, seeds, out, ray=ray, force=True, **settings)
    seconds = time.time() - start
    bad = [t.status for t in result.trials if t.status != "ok"]
    if bad:
        raise SystemExit(f"{path.name}: trials failed: {bad}")
    return seconds, [btc.show(out / t.folder / f"{result_task(path)}.bt") for t in result.trials]


def result_task(path: Path) -> str:
    program = btc.load(path)
    assert program.task is not None
    return program.task.name


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--full", action="store_true", help="the examples' own budgets")
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sweep.json"))
    parser.add_argument("--render", metavar="JSON", help="print the README's table from a result file")
    args = parser.parse_args(argv)
    if args.render:
        print(render(json.loads(Path(args.render).read_text())))
        return
    seeds = list(range(args.seeds))
    settings = {} if args.full else dict(REDUCED)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            path = ROOT / "examples" / f"{task}.bt"
            row: dict = {"task": task, "seeds": len(seeds), "settings": settings}
            row["sequential_s"], trees = sequential(path, seeds, settings, Path(tmp) / task / "sequential")
            print(f"{task}: sequential {row['sequential_s']:.1f} s", flush=True)
            row["pool_s"], pool_trees = swept(path, seeds, settings, Path(tmp) / task / "pool", None)
            print(f"{task}: pool {row['pool_s']:.1f} s", flush=True)
            row["same_trees"] = pool_trees == trees
            if not args.no_ray:
                row["ray_s"], ray_trees = swept(path, seeds, settings, Path(tmp) / task / "ray", "local")
                print(f"{task}: ray {row['ray_s']:.1f} s", flush=True)
                row["same_trees"] = row["same_trees"] and ray_trees == trees
            rows.append(row)
    data = {
        "machine": cpu(),
        "python": platform.python_version(),
        "date": datetime.date.today().isoformat(),
        "command": "python benchmarks/sweep.py" + (" --full" if args.full else ""),
        "rows": rows,
    }
    Path(args.out).write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


def render(data: dict) -> str:
    """The README's table: wall time of the sequential loop, the pool and Ray, and the
    speed-ups against the loop."""
    settings = data["rows"][0]["settings"]
    budget = ", ".join(f"{k} = {v:,}" for k, v in settings.items()) or "the examples' own budgets"
    lines = [
        f"Sweeps, {data['machine']}, Python {data['python']}; {data['date']}; {data['rows'][0]['seeds']} seeds per task, "
        f"each synthesis with its example's settings and {budget} (`{data['command']}`).",
        "",
        "| task | one after another | `btc sweep` (pool) | speed-up | `btc sweep --ray` (local Ray) | speed-up | same trees |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in data["rows"]:
        ray = f"{r['ray_s']:.0f} s | {r['sequential_s'] / r['ray_s']:.2f}×" if "ray_s" in r else "— | —"
        lines.append(
            f"| {r['task']} | {r['sequential_s']:.0f} s | {r['pool_s']:.0f} s | {r['sequential_s'] / r['pool_s']:.2f}× | {ray} | "
            f"{'yes' if r['same_trees'] else 'no'} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
