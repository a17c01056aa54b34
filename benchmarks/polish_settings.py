"""Polishing's settings compared on many draws: polish alone, from tree files `btc synth`
wrote (``extracted.bt``, the tree polishing starts from when fine-tuning is off), once per
polishing seed, each result scored by the hard tree over ``--episodes`` episodes.

From a fixed input tree polishing's outcome is a draw — which candidates it samples,
which of them reach the goal — and one synthesis seed is one draw, so a setting is judged
here on the mean over many seeds and several input trees, not on one run.

    python benchmarks/polish_settings.py out0/extracted.bt out1/extracted.bt out2/extracted.bt \\
        --steps 50000 --seeds 16 --setting population=8,episodes=1,sigma=1 \\
        --setting population=16,episodes=1,sigma=1

prints, for every setting, each input's mean over the seeds and the mean ± std over every
(input, seed) pair, and with ``--out`` writes the raw scores as JSON.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py

KEYS = {"population": int, "episodes": int, "sigma": float}


def parse_setting(text: str) -> dict:
    out = {}
    for item in text.split(","):
        key, _, value = item.partition("=")
        if key not in KEYS:
            raise SystemExit(f"--setting: unknown key {key!r}; the keys are {', '.join(KEYS)}")
        out[key] = KEYS[key](value)
    return out


def main(argv=None) -> None:
    import btc

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("trees", nargs="+", help=".bt files with a task and a tree")
    parser.add_argument("--steps", type=int, required=True, help="polishing budget (environment steps)")
    parser.add_argument("--seeds", type=int, default=8, help="polishing seeds 0..N-1 per input tree")
    parser.add_argument("--episodes", type=int, default=200, help="episodes scoring each result (seeds 0, 1, ...)")
    parser.add_argument("--setting", action="append", required=True, help="population=P,episodes=E,sigma=S")
    parser.add_argument("--out", help="write the raw scores here (JSON)")
    args = parser.parse_args(argv)

    settings = [parse_setting(text) for text in args.setting]
    try:
        programs = [btc.load(path) for path in args.trees]
    except btc.CompileError as e:
        raise SystemExit(e.report()) from None
    rows = []
    for text, setting in zip(args.setting, settings):
        per_tree = []
        for path, program in zip(args.trees, programs):
            scores = []
            for seed in range(args.seeds):
                result = btc.polish(program, args.steps, seed=seed, **setting)
                score = btc.evaluate(result.program, episodes=args.episodes, seed=0)
                scores.append(score.mean)
            per_tree.append(scores)
            print(f"{text:<40} {path}: mean {np.mean(scores):8.2f}  ({' '.join(f'{s:.1f}' for s in scores)})", flush=True)
        pooled = np.array(per_tree).ravel()
        print(f"{text:<40} all: {pooled.mean():.2f} ± {pooled.std():.2f} over {pooled.size} runs", flush=True)
        rows.append({"setting": setting, "trees": args.trees, "scores": per_tree, "mean": float(pooled.mean())})
    if args.out:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        command = " ".join(["python benchmarks/polish_settings.py", *(sys.argv[1:] if argv is None else argv)])
        meta = {"machine": cpu(), "date": stamp, "steps": args.steps, "episodes": args.episodes, "command": command}
        Path(args.out).write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
