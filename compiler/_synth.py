"""``btc synth``: the synthesis pipeline, one function per stage.

    settings → lower (derivation graph) → search (PPO over ω and θ) → choose a tree
             → write the outputs

Search trains the soft derivation graph (:mod:`btc.runtime.soft`) with PPO
(:mod:`btc.runtime.ppo`).  Choosing a tree is, for now, the greedy architecture: the most
likely production at every position, with the trained θ.  Extraction (the paper's
Algorithm 1) and fine-tuning slot in between :func:`search` and :func:`write_outputs`.
"""

from __future__ import annotations

import csv
import os
import sys
import time
from dataclasses import dataclass, field

from btc.runtime.tree import Tree

from ._check import Program, load, min_heights
from ._lower import lower
from ._print import program_text
from ._source import CompileError


@dataclass
class SearchResult:
    graph: object  # DerivationGraph
    model: object  # SoftGraph with the kept ω, θ
    history: list = field(default_factory=list)  # one dict per PPO update
    env_steps: int = 0
    seconds: float = 0.0
    interrupted: bool = False


@dataclass
class Synthesis:
    """What :func:`synthesize` returns: the program, the settings used, the search and the
    chosen tree."""

    program: Program
    settings: dict
    search: SearchResult
    tree: Tree

    @property
    def task(self):
        return self.program.task

    @property
    def env_steps(self) -> int:
        return self.search.env_steps


# ---- stages ---------------------------------------------------------------------------


def settings_for(program: Program, seed=None, steps=None, depth=None) -> dict:
    """The synth block's settings with the command line's overrides, checked."""
    if program.grammar is None:
        raise CompileError(None, "no grammar block: btc synth searches the trees a grammar derives", path=program.path)
    if program.task is None:
        raise CompileError(None, "no task block: btc synth needs the task to train in", path=program.path)
    settings = dict(program.synth)
    for name, value in (("seed", seed), ("search", steps), ("depth", depth)):
        if value is not None:
            settings[name] = value
    need = min_heights(program.grammar)[program.grammar.start]
    if need > settings["depth"]:
        raise CompileError(
            program.grammar.spans[program.grammar.start],
            f"start symbol '{program.grammar.start}' needs depth {need} to derive a complete tree; depth {settings['depth']} is too small",
        )
    return settings


def search(program: Program, settings: dict, progress=None) -> SearchResult:
    """Train the derivation graph with PPO for ``settings['search']`` environment steps.
    ``progress(row)`` is called after every update.  Ctrl-C stops the search; the result
    then holds the best parameters so far (by recent mean return)."""
    from btc.runtime.ppo import PPOConfig, PPOTrainer

    graph = lower(program.grammar, settings["depth"])
    trainer = PPOTrainer(graph, program.task, PPOConfig.from_settings(settings))
    result = SearchResult(graph, trainer.model)
    start = time.time()
    try:
        for update in trainer.run():
            row = update.as_dict()
            result.history.append(row)
            result.env_steps = update.step
            if progress is not None:
                progress(row)
    except KeyboardInterrupt:
        result.interrupted = True
    if trainer.best is not None:
        trainer.model.load_state_dict(trainer.best, strict=False)
    result.seconds = time.time() - start
    return result


def greedy_tree(program: Program, result: SearchResult) -> Tree:
    """The most likely production at every position, with the trained θ."""
    from btc.runtime.soft import tree_of

    return Tree(program.task.name, tree_of(result.graph, result.model))


def architectures_text(result: SearchResult, top: int = 3) -> str:
    """The ``top`` most likely productions at every position that has a choice."""
    probs = result.model.choice_probs()
    lines = ["# position (nonterminal, level, parent): probability production, most likely first"]
    for pos in result.graph.positions:
        if pos.index not in probs:
            continue
        p = probs[pos.index]
        order = sorted(range(len(p)), key=lambda i: -p[i])[:top]
        parent = "root" if pos.parent is None else f"parent {pos.parent}"
        choices = "  |  ".join(f"{p[i]:.3f} {pos.productions[i].label}" for i in order)
        lines.append(f"{pos.index:4d} ({pos.nonterminal}, level {pos.level}, {parent}):  {choices}")
    return "\n".join(lines) + "\n"


def write_outputs(out_dir: str, program: Program, settings: dict, result: SearchResult, tree: Tree) -> list:
    """graph.pt, metrics.csv, learning_curve.png, architectures.txt and <task>.bt; returns
    the paths written."""
    import torch

    os.makedirs(out_dir, exist_ok=True)
    paths = []

    def path(name):
        paths.append(os.path.join(out_dir, name))
        return paths[-1]

    torch.save(result.model.state_dict(), path("graph.pt"))
    with open(path("metrics.csv"), "w", newline="") as f:
        if result.history:
            writer = csv.DictWriter(f, fieldnames=list(result.history[0]))
            writer.writeheader()
            writer.writerows(result.history)
    plot_learning_curve(result.history, path("learning_curve.png"), program.task.name)
    with open(path("architectures.txt"), "w") as f:
        f.write(architectures_text(result))
    header = (
        f"# Synthesized by `btc synth {program.path}`: seed {settings['seed']}, depth {settings['depth']}, "
        f"{result.env_steps} environment steps of search; the greedy architecture."
    )
    with open(path(f"{program.task.name}.bt"), "w") as f:
        f.write(program_text(program.task_text, program.user_node_texts(), tree, header=header))
    return paths


def plot_learning_curve(history: list, path: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=120)
    steps = [r["step"] for r in history]
    ax.plot(steps, [r["mean_return"] for r in history], color="tab:blue")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean return (soft policy)", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(steps, [r["arch_entropy"] for r in history], color="tab:orange")
    ax2.set_ylabel("ω entropy (nats)", color="tab:orange")
    ax.set_title(f"btc synth: {title}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---- the pipeline -----------------------------------------------------------------------


def synthesize(path: str, seed=None, steps=None, depth=None, progress=None) -> Synthesis:
    """Load ``path``, search its grammar and choose a tree (no files written)."""
    program = load(path)
    settings = settings_for(program, seed, steps, depth)
    result = search(program, settings, progress)
    return Synthesis(program, settings, result, greedy_tree(program, result))


class ProgressLine:
    """A one-line progress display on stderr: steps, mean return, ω entropy, time."""

    def __init__(self, total: int, stream=None):
        self.total, self.stream = total, stream or sys.stderr

    def __call__(self, row: dict) -> None:
        frac = min(row["step"] / max(self.total, 1), 1.0)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        self.stream.write(
            f"\r[{bar}] {row['step']:>8,}/{self.total:,} steps  mean return {row['mean_return']:8.2f}  "
            f"ω entropy {row['arch_entropy']:.3f}  {row['seconds']:5.0f}s"
        )
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()


def run_synth(path: str, out_dir: str, seed=None, steps=None, depth=None, show_progress: bool = True) -> str:
    """``btc synth``: the pipeline with a progress line, then the files.  Returns the
    summary line."""
    program = load(path)
    settings = settings_for(program, seed, steps, depth)
    line = ProgressLine(settings["search"]) if show_progress else None
    try:
        result = search(program, settings, line)
    finally:
        if line is not None:
            line.close()
    tree = greedy_tree(program, result)
    paths = write_outputs(out_dir, program, settings, result, tree)
    state = "interrupted after" if result.interrupted else "searched"
    return f"{state} {result.env_steps:,} environment steps in {result.seconds:.0f}s; wrote " + ", ".join(paths)
