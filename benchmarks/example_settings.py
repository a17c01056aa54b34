"""What each example's synth settings buy: every example synthesized as written and with its
synth block reduced to budgets and depth (search, finetune, polish, depth; every other
setting at btc's default), on the same seeds, each final tree scored by the hard tree.
The variant ``each`` synthesizes the example once per setting it keeps, with only that one
back at its default ("without gamma"): what each setting buys on its own; "without
precondition+normalize" puts several back at once.

A setting an example keeps must say in a comment what it buys; this is the measurement
those comments quote.  ``--set KEY=VALUE`` applies to the reduced block only (a candidate
default tried on every example).

    python benchmarks/example_settings.py --seeds 3 --out benchmarks/results/example_settings.json
    python benchmarks/example_settings.py --examples acrobot,cartpole --seeds 1 --variants reduced
    python benchmarks/example_settings.py --examples mountaincar --variants each --episodes 1000 --out F.json
    python benchmarks/example_settings.py --render benchmarks/results/example_settings.json
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import platform
import sys
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
from _machine import cpu  # benchmarks/_machine.py
from _results import machine_of, with_rows  # benchmarks/_results.py
from _settings import setting  # benchmarks/_settings.py

import btc

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["cartpole", "acrobot", "mountaincar", "mountaincar_continuous", "pendulum"]
KEPT = ("depth", "search", "finetune", "polish")  # what a reduced block keeps
EPISODES = 200


def reduced(program, extra: dict) -> dict:
    """Keyword settings that put every setting but the budgets and depth back to its default."""
    default = btc.SynthConfig()
    out = {
        f.name: getattr(default, f.name)
        for f in dataclasses.fields(btc.SynthConfig)
        if f.name not in KEPT and getattr(program.synth, f.name) != getattr(default, f.name)
    }
    return {**out, **extra}


def kept_settings(program) -> list:
    """The settings an example's synth block sets beyond budgets and depth, in SynthConfig's order."""
    return list(reduced(program, {}))


def variant_settings(program, variant: str, extra: dict) -> dict:
    """The keyword settings a variant synthesizes the example with: "as written" none,
    "reduced" every setting but budgets and depth at its default, "without gamma" that one
    at its default, "without precondition+normalize" each of them."""
    if variant == "reduced":
        return reduced(program, extra)
    if variant.startswith("without "):
        return {key: getattr(btc.SynthConfig(), key) for key in variant.removeprefix("without ").split("+")}
    return {}


def run(example: str, variant: str, seed: int, episodes: int, extra: dict) -> dict:
    path = ROOT / "examples" / f"{example}.bt"
    program = btc.load(path)
    settings = variant_settings(program, variant, extra)
    result = btc.synthesize(program, seed=seed, eval_episodes=episodes, **settings)
    return dict(
        example=example,
        variant=variant + "".join(f", {k} = {v}" for k, v in sorted(extra.items())) if variant == "reduced" else variant,
        seed=seed,
        machine=cpu(),
        mean=result.score.mean,
        std=result.score.std,
        episodes=result.score.episodes,
        env_steps=result.env_steps,
        stages=[s.line() for s in result.stages],
        tree=btc.show(result),
        train_s=round(result.seconds, 1),
        returns=[round(float(r), 4) for r in result.score.returns],
    )


def render(data: dict) -> str:
    rows = data["rows"]
    lines = [
        f"Example settings, each row's machine in its column; Python 3.11.7; the last run {data['date']}.",
        "",
        "| example | synth block | machine | seeds | hard-tree episodes per seed | score (pooled) | per-seed means |",
        "|---|---|---|---:|---:|---|---|",
    ]
    keys = sorted(
        {(r["example"], r["variant"], machine_of(r)) for r in rows}, key=lambda k: (EXAMPLES.index(k[0]), k[1] != "as written", k[1], k[2])
    )
    for example, variant, machine in keys:
        mine = sorted(
            (r for r in rows if (r["example"], r["variant"], machine_of(r)) == (example, variant, machine)),
            key=lambda r: r["seed"],
        )
        pooled = np.concatenate([r["returns"] for r in mine])
        means = ", ".join(f"{r['mean']:.2f}" for r in mine)
        label = variant.replace("reduced", "budgets + depth only")
        where = machine.removesuffix(", 2 cores")
        episodes = "/".join(sorted({str(r["episodes"]) for r in mine}))
        lines.append(f"| {example} | {label} | {where} | {len(mine)} | {episodes} | {pooled.mean():.2f} ± {pooled.std():.2f} | {means} |")
    commands = sorted({r["command"] for r in rows})
    lines += ["", "Commands:", "", *[f"    {c}" for c in commands]]
    return "\n".join(lines) + "\n"


def example_variant_seed_machine(row: dict) -> tuple:
    return (row["example"], row["variant"], row["seed"], machine_of(row))


def main(argv=None) -> None:
    import torch

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--examples", type=lambda s: s.split(","), default=EXAMPLES)
    ap.add_argument("--variants", type=lambda s: s.split(","), default=["as written", "reduced"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=EPISODES)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a setting for the reduced block")
    ap.add_argument("--out", type=Path, default=None, help="result file; rows are added (same example, variant, seed replaced)")
    ap.add_argument("--render", type=Path, default=None, help="print the table of a result file and exit")
    ap.add_argument("--merge", type=Path, action="append", default=[], help="add a result file's rows to --out and exit (repeatable)")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())))
        return
    if args.merge:
        if args.out is None:
            raise SystemExit("--merge needs --out: the result file the rows go into")
        data = json.loads(args.out.read_text())
        for path in args.merge:
            other = json.loads(path.read_text())
            data["rows"] = with_rows(data["rows"], other["rows"], example_variant_seed_machine)
            data["date"] = max(data["date"], other["date"])  # the table's "last run"
        args.out.write_text(json.dumps(data, indent=1) + "\n")
        print(render(data))
        return
    unknown = set(args.examples) - set(EXAMPLES)
    if unknown or not all(v in ("as written", "reduced", "each") or v.startswith("without ") for v in args.variants):
        raise SystemExit(f"examples: {', '.join(EXAMPLES)}; variants: as written, reduced, each, without SETTING, without SETTING+SETTING")
    extra = dict(setting(kv) for kv in args.set)
    command = " ".join(["python benchmarks/example_settings.py", *(sys.argv[1:] if argv is None else argv)])
    data = {"machine": f"{cpu()}, Python {platform.python_version()}", "episodes": args.episodes, "rows": []}
    if args.out and args.out.exists():
        data = json.loads(args.out.read_text())
    for example in args.examples:
        each = [f"without {key}" for key in kept_settings(btc.load(ROOT / "examples" / f"{example}.bt"))]
        for variant in (v for given in args.variants for v in (each if given == "each" else [given])):
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                row = run(example, variant, seed, args.episodes, extra) | {"command": command}
                print(f"{example} [{row['variant']}] seed {seed}: {row['mean']:.2f} ± {row['std']:.2f}", file=sys.stderr)
                data["rows"] = with_rows(data["rows"], [row], example_variant_seed_machine)
                data["date"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
                if args.out:
                    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


if __name__ == "__main__":
    main()
