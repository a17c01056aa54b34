"""``btc synth``: the synthesis pipeline, one function per stage.

    settings → lower (derivation graph) → search (PPO over ω and θ)
             → extract (Algorithm 1, or greedy) → fine-tune (PPO on the tree, T → 0)
             → polish (CEM on the tree's parameters, scored by the hard tree)
             → prune (drop nodes that never run) → evaluate (hard tree) → write the outputs

Search trains the soft derivation graph (:mod:`btc.runtime.soft`) with PPO
(:mod:`btc.runtime.ppo`); extraction (:mod:`._extract`) turns ω and θ into one discrete
tree; fine-tuning (:mod:`btc.runtime.finetune`) trains that tree's parameters while the
gate temperature anneals; polishing (:mod:`btc.runtime.polish`) searches the tree's
parameters without gradients, scoring candidates with the tick interpreter; pruning (:mod:`btc.runtime.prune`) drops what never ran; the
final score is the hard tree's, ticked by the interpreter.  Ctrl-C during a training stage
ends it and the pipeline goes straight to writing the best tree so far and the logs.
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
    """What :func:`synthesize` returns: the program, the settings used, each stage's
    result, the final tree and its hard-tree score."""

    program: Program
    settings: dict
    search: SearchResult
    extracted: Tree
    tree: Tree
    finetuned: object = None  # FinetuneResult, or None when fine-tuning did not run
    polished: object = None  # PolishResult, or None when polishing did not run
    pruned: object = None  # PruneReport, or None
    score: object = None  # Score of the final tree, or None when interrupted
    seconds: float = 0.0
    stopped: bool = False  # Ctrl-C during the final evaluation

    @property
    def task(self):
        return self.program.task

    @property
    def env_steps(self) -> int:
        """Training environment steps: search, fine-tuning and polishing."""
        return self.search.env_steps + sum(stage.env_steps for stage in (self.finetuned, self.polished) if stage)

    @property
    def interrupted(self) -> bool:
        stages = (self.search, self.finetuned, self.polished)
        return self.stopped or any(stage.interrupted for stage in stages if stage)


# ---- stages ---------------------------------------------------------------------------


def settings_for(program: Program, seed=None, steps=None, depth=None, extract=None, finetune=None, episodes=None, polish=None) -> dict:
    """The synth block's settings with the command line's overrides, checked."""
    if program.grammar is None:
        raise CompileError(None, "no grammar block: btc synth searches the trees a grammar derives", path=program.path)
    if program.task is None:
        raise CompileError(None, "no task block: btc synth needs the task to train in", path=program.path)
    settings = dict(program.synth)
    overrides = (
        ("seed", seed), ("search", steps), ("depth", depth), ("extract", extract), ("finetune", finetune), ("eval_episodes", episodes),
        ("polish", polish),
    )
    for name, value in overrides:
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
    from btc.runtime.soft import SoftGraph

    graph = lower(program.grammar, settings["depth"])
    config = PPOConfig.from_settings(settings)
    model = SoftGraph(
        graph, program.task, config.temperature, seed=config.seed, log_std=config.log_std, default_scale=settings["default_scale"]
    )
    perturb_nodes(model, {"action": settings["action_noise"], "condition": settings["condition_noise"]}, settings["seed"])
    trainer = PPOTrainer(graph, program.task, config, model=model)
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


def perturb_nodes(model, std: dict, seed: int) -> None:
    """Add N(0, std[kind]²) noise, seeded, to the initial parameters of every node of each
    kind ("action", "condition").  With constant actions that all start at 0 the initial
    policy is uniform noise, tick by tick; random constants and random conditions make it
    a random deterministic switch between actions, whose exploration is coherent over
    time (what sparse-reward tasks like MountainCar need)."""
    import numpy as np
    import torch

    rng = np.random.default_rng([seed, 1])
    with torch.no_grad():
        for g, sites in enumerate(model.site_groups):
            s = std.get(sites[0].node.kind, 0.0)
            if s <= 0:
                continue
            for p in model.theta[f"g{g}"].values():
                p.add_(torch.as_tensor(rng.normal(0.0, s, p.shape), dtype=p.dtype))


def greedy_tree(program: Program, result: SearchResult) -> Tree:
    """The most likely production at every position, with the trained θ: what the search
    alone stands for (no catch-all, no fine-tuning)."""
    from btc.runtime.soft import tree_of

    return Tree(program.task.name, tree_of(result.graph, result.model))


def extract_tree(program: Program, settings: dict, result: SearchResult) -> Tree:
    """The discrete tree the trained graph stands for, by the ``extract`` setting."""
    from ._extract import extract, weights_of

    omega, theta = weights_of(result.model)
    return Tree(program.task.name, extract(result.graph, omega, theta, program.task, settings["extract"]))


def finetune_tree(program: Program, settings: dict, tree: Tree, progress=None):
    """PPO on the tree's parameters for ``settings['finetune']`` steps, gates annealed."""
    from btc.runtime.finetune import finetune
    from btc.runtime.ppo import PPOConfig

    config = PPOConfig.from_settings(
        settings, steps=settings["finetune"], lr=settings["finetune_lr"], temperature=settings["finetune_temperature"],
        entropy=settings["finetune_entropy"],
    )
    return finetune(
        program.task, tree.root, config, evaluations=settings["finetune_evals"], default_scale=settings["default_scale"], progress=progress
    )


def polish_tree(program: Program, settings: dict, tree: Tree, progress=None):
    """The cross-entropy method on the tree's parameters for ``settings['polish']`` steps."""
    from btc.runtime.polish import polish

    return polish(
        program.task, tree.root, settings["polish"], population=settings["polish_population"],
        episodes=settings["polish_episodes"], sigma=settings["polish_sigma"], seed=settings["seed"], progress=progress,
    )


def prune_and_evaluate(program: Program, settings: dict, tree: Tree):
    """The final score — the hard tree ticked by the interpreter over ``eval_episodes``
    episodes from seed 0, as ``btc eval`` runs them — and, counted in the same episodes,
    the tree without the nodes that never ran.  Pruning provably changes no action on a
    counted tick, so the pruned tree scores exactly the same on these episodes."""
    from btc.runtime.prune import prune

    root, report, score = prune(program.task, tree.root, episodes=settings["eval_episodes"], seed=0)
    return Tree(tree.name, root), report, score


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


def write_outputs(out_dir: str, synthesis: "Synthesis") -> list:
    """graph.pt, metrics.csv, learning_curve.png, architectures.txt, extracted.bt and
    <task>.bt; returns the paths written."""
    import torch

    program, settings, result = synthesis.program, synthesis.settings, synthesis.search
    os.makedirs(out_dir, exist_ok=True)
    paths = []

    def path(name):
        paths.append(os.path.join(out_dir, name))
        return paths[-1]

    torch.save(result.model.state_dict(), path("graph.pt"))
    rows = metrics_rows(synthesis)
    with open(path("metrics.csv"), "w", newline="") as f:
        fields = list(dict.fromkeys(k for row in rows for k in row))
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    plot_learning_curve(rows, path("learning_curve.png"), program.task.name)
    with open(path("architectures.txt"), "w") as f:
        f.write(architectures_text(result))
    origin = f"# Synthesized by `btc synth {os.path.basename(program.path)}`: seed {settings['seed']}, depth {settings['depth']}"
    method = "greedy" if settings["extract"][0] == "greedy" else f"fallback(threshold = {settings['extract'][1]}, order = {settings['extract'][2]})"
    with open(path("extracted.bt"), "w") as f:
        header = f"{origin}; the tree extracted by {method} after {result.env_steps} steps of search, before fine-tuning."
        f.write(program_text(program.task_text, program.user_node_texts(), synthesis.extracted, header=header))
    with open(path(f"{program.task.name}.bt"), "w") as f:
        f.write(program_text(program.task_text, program.user_node_texts(), synthesis.tree, header=summary_header(synthesis, origin)))
    return paths


def summary_header(synthesis: "Synthesis", origin: str) -> str:
    lines = [f"{origin}; {synthesis.env_steps} environment steps of training."]
    if synthesis.score is not None:
        s = synthesis.score
        lines.append(f"# Hard tree over {s.episodes} episodes (btc eval --episodes {s.episodes}): {s.mean:.2f} ± {s.std:.2f}.")
    if synthesis.pruned is not None and synthesis.pruned.dropped:
        lines += ["# " + line for line in synthesis.pruned.lines()]
    if synthesis.interrupted:
        lines.append("# Interrupted: this is the best tree found before the stop.")
    return "\n".join(lines)


def metrics_rows(synthesis: "Synthesis") -> list:
    """One row per PPO update of both training stages, with a ``stage`` column and the
    environment steps counted across stages."""
    rows = [{"stage": "search", **row} for row in synthesis.search.history]
    offset = synthesis.search.env_steps
    for name, stage in (("finetune", synthesis.finetuned), ("polish", synthesis.polished)):
        if stage is not None:
            rows += [{"stage": name, **row, "step": row["step"] + offset} for row in stage.history]
            offset += stage.env_steps
    return rows


def plot_learning_curve(history: list, path: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.5), dpi=120)
    search = [r for r in history if r.get("stage", "search") == "search"]
    tune = [r for r in history if r.get("stage") == "finetune"]
    ax.plot([r["step"] for r in search], [r["mean_return"] for r in search], color="tab:blue", label="search (soft policy)")
    if tune:
        ax.plot([r["step"] for r in tune], [r["mean_return"] for r in tune], color="tab:green", label="fine-tune (soft policy)")
        hard = [r for r in tune if r.get("hard_mean") is not None]
        ax.plot([r["step"] for r in hard], [r["hard_mean"] for r in hard], "o", ms=3, color="black", label="fine-tune (hard tree)")
        ax.axvline(tune[0]["step"], color="grey", lw=0.8, ls="--")
    polish = [r for r in history if r.get("stage") == "polish"]
    if polish:
        ax.plot([r["step"] for r in polish], [r["mean_return"] for r in polish], color="tab:purple", label="polish (hard trees, mean)")
        ax.plot([r["step"] for r in polish], [r["best_return"] for r in polish], "^", ms=3, color="tab:purple", label="polish (best hard tree)")
        ax.axvline(polish[0]["step"], color="grey", lw=0.8, ls="--")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean return")
    ax.legend(loc="lower right", fontsize=7)
    ax2 = ax.twinx()
    ax2.plot([r["step"] for r in search], [r["arch_entropy"] for r in search], color="tab:orange", lw=0.8)
    ax2.set_ylabel("ω entropy (nats)", color="tab:orange")
    ax.set_title(f"btc synth: {title}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---- the pipeline -----------------------------------------------------------------------


def synthesize(
    path: str, seed=None, steps=None, depth=None, extract=None, finetune=None, episodes=None, polish=None, progress=None
) -> Synthesis:
    """Load ``path`` and run every stage (no files written).  ``progress(stage, row)`` is
    called after every PPO update of the search and of fine-tuning, and after every
    polishing generation."""
    program = load(path)
    settings = settings_for(program, seed, steps, depth, extract, finetune, episodes, polish)
    return run_stages(program, settings, progress)


def run_stages(program: Program, settings: dict, progress=None) -> Synthesis:
    start = time.time()

    def report(stage):
        return None if progress is None else (lambda row: progress(stage, row))

    result = search(program, settings, report("search"))
    extracted = extract_tree(program, settings, result)
    synthesis = Synthesis(program, settings, result, extracted, extracted)
    if not result.interrupted and settings["finetune"] > 0:
        synthesis.finetuned = finetune_tree(program, settings, extracted, report("finetune"))
        synthesis.tree = Tree(extracted.name, synthesis.finetuned.root)
    if not synthesis.interrupted and settings["polish"] > 0:
        synthesis.polished = polish_tree(program, settings, synthesis.tree, report("polish"))
        synthesis.tree = Tree(extracted.name, synthesis.polished.root)
    if not synthesis.interrupted:
        try:
            synthesis.tree, synthesis.pruned, synthesis.score = prune_and_evaluate(program, settings, synthesis.tree)
        except KeyboardInterrupt:
            synthesis.stopped = True
    synthesis.seconds = time.time() - start
    return synthesis


class ProgressLine:
    """A one-line progress display on stderr: stage, steps, mean return, ω entropy or the
    gate temperature, time."""

    def __init__(self, settings: dict, stream=None):
        self.totals = {stage: settings[stage] for stage in ("search", "finetune", "polish")}
        self.stream = stream or sys.stderr
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()  # else a line per tenth
        self.stage = None
        self.tenth = -1

    def __call__(self, stage: str, row: dict) -> None:
        if stage != self.stage:
            if self.stage is not None and self.live:
                self.stream.write("\n")
            self.stage, self.tenth = stage, -1
        total = self.totals[stage]
        frac = min(row["step"] / max(total, 1), 1.0)
        if not self.live and int(10 * frac) == self.tenth:
            return
        self.tenth = int(10 * frac)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        if stage == "search":
            extra = f"ω entropy {row['arch_entropy']:.3f}"
        elif stage == "finetune":
            extra = f"temperature {row['temperature']:.3f}"
        else:
            extra = f"best {row['best_return']:.2f}"
        text = (
            f"{stage:>8} [{bar}] {row['step']:>8,}/{total:,} steps  mean return {row['mean_return']:8.2f}  "
            f"{extra}  {row['seconds']:5.0f}s"
        )
        self.stream.write("\r" + text if self.live else text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.stage is not None and self.live:
            self.stream.write("\n")
            self.stream.flush()


def run_synth(
    path: str, out_dir: str, seed=None, steps=None, depth=None, extract=None, finetune=None, episodes=None, polish=None, show_progress=True
):
    """``btc synth``: the pipeline with a progress line, then the files.  Returns the
    summary text and whether a stage was interrupted."""
    program = load(path)
    settings = settings_for(program, seed, steps, depth, extract, finetune, episodes, polish)
    line = ProgressLine(settings) if show_progress else None
    try:
        synthesis = run_stages(program, settings, line)
    finally:
        if line is not None:
            line.close()
    paths = write_outputs(out_dir, synthesis)
    return summary_text(synthesis, paths), synthesis.interrupted


def summary_text(synthesis: Synthesis, paths: list) -> str:
    from btc.runtime.tree import count_nodes, count_params

    root = synthesis.tree.root
    lines = []
    if synthesis.interrupted:
        lines.append("interrupted: kept the best tree found so far")
    lines.append(
        f"trained {synthesis.env_steps:,} environment steps in {synthesis.seconds:.0f}s "
        f"(search {synthesis.search.env_steps:,}, fine-tuning {synthesis.finetuned.env_steps if synthesis.finetuned else 0:,}, "
        f"polishing {synthesis.polished.env_steps if synthesis.polished else 0:,})"
    )
    if synthesis.pruned is not None:
        lines += synthesis.pruned.lines()
    if synthesis.score is not None:
        s = synthesis.score
        lines.append(f"hard tree: {s.mean:.2f} ± {s.std:.2f} over {s.episodes} episodes; {count_nodes(root)} nodes, {count_params(root)} parameters")
    lines.append("wrote " + ", ".join(paths))
    return "\n".join(lines)
