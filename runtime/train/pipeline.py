"""The synthesis pipeline on runtime formats: a derivation graph and a task in, a scored
discrete tree out.

    search (PPO over ω and θ) → extract (Algorithm 1, or greedy)
    → fine-tune (PPO on the tree, T → 0) → polish (CEM on the tree's parameters, scored
    by the hard tree) → prune (drop nodes that never run) → evaluate (hard tree)

Search trains the soft derivation graph (:mod:`.soft`) with PPO (:mod:`.ppo`);
extraction (:mod:`.extract`) turns ω and θ into one tree; fine-tuning (:mod:`.finetune`)
trains its parameters while the gate temperature anneals; polishing (:mod:`.polish`)
searches them without gradients; pruning (:mod:`.prune`) drops what never ran.  The final
score is the hard tree's, ticked by the interpreter.  Ctrl-C during a training stage ends
it, and the pipeline goes straight to the end with the best tree so far.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from ..evaluate import Score
from ..graph import DerivationGraph
from ..task import Task
from ..tree import Tree
from .config import SynthConfig
from .extract import extract, weights_of
from .finetune import FinetuneResult, finetune
from .polish import PolishResult, polish
from .ppo import PPOConfig, PPOTrainer
from .prune import PruneReport, prune
from .soft import SoftGraph, tree_of

Progress = Callable[[str, dict], None]  # (stage, row) after every update or generation


@dataclass
class SearchResult:
    graph: DerivationGraph
    model: SoftGraph  # with the kept ω, θ
    history: list = field(default_factory=list)  # one dict per PPO update
    env_steps: int = 0
    seconds: float = 0.0
    interrupted: bool = False


@dataclass
class Run:
    """Each stage's result, the final tree and its hard-tree score."""

    task: Task
    config: SynthConfig
    search: SearchResult
    extracted: Tree
    tree: Tree
    finetuned: FinetuneResult | None = None  # None when fine-tuning did not run
    polished: PolishResult | None = None  # None when polishing did not run
    pruned: PruneReport | None = None
    score: Score | None = None  # the final tree's; None when interrupted
    seconds: float = 0.0
    stopped: bool = False  # Ctrl-C during the final evaluation

    @property
    def env_steps(self) -> int:
        """Training environment steps: search, fine-tuning and polishing."""
        return self.search.env_steps + sum(stage.env_steps for stage in (self.finetuned, self.polished) if stage)

    @property
    def interrupted(self) -> bool:
        stages = (self.search, self.finetuned, self.polished)
        return self.stopped or any(stage.interrupted for stage in stages if stage)


def search(graph: DerivationGraph, task: Task, config: SynthConfig, progress: Callable[[dict], None] | None = None) -> SearchResult:
    """Train the derivation graph with PPO for ``config.search`` environment steps.
    ``progress(row)`` is called after every update.  Ctrl-C stops the search; the result
    then holds the best parameters so far (by recent mean return)."""
    ppo = PPOConfig.of(config)
    model = SoftGraph(graph, task, ppo.temperature, seed=ppo.seed, log_std=ppo.log_std, default_scale=config.default_scale)
    perturb_nodes(model, {"action": config.action_noise, "condition": config.condition_noise}, config.seed)
    trainer = PPOTrainer(graph, task, ppo, model=model)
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


def perturb_nodes(model: SoftGraph, std: dict, seed: int) -> None:
    """Add N(0, std[kind]²) noise, seeded, to the initial parameters of every node of each
    kind ("action", "condition").  With constant actions that all start at 0 the initial
    policy is uniform noise, tick by tick; random constants and random conditions make it
    a random deterministic switch between actions, whose exploration is coherent over
    time (what sparse-reward tasks like MountainCar need)."""
    rng = np.random.default_rng([seed, 1])
    with torch.no_grad():
        for g, sites in enumerate(model.site_groups):
            s = std.get(sites[0].node.kind, 0.0)
            if s <= 0:
                continue
            for p in model.theta[f"g{g}"].values():
                p.add_(torch.as_tensor(rng.normal(0.0, s, p.shape), dtype=p.dtype))


def greedy_tree(task: Task, result: SearchResult) -> Tree:
    """The most likely production at every position, with the trained θ: what the search
    alone stands for (no catch-all, no fine-tuning)."""
    return Tree(task.name, tree_of(result.graph, result.model))


def extract_tree(task: Task, config: SynthConfig, result: SearchResult) -> Tree:
    """The discrete tree the trained graph stands for, by the ``extract`` setting."""
    omega, theta = weights_of(result.model)
    return Tree(task.name, extract(result.graph, omega, theta, task, config.extract))


def finetune_tree(task: Task, config: SynthConfig, tree: Tree, progress=None) -> FinetuneResult:
    """PPO on the tree's parameters for ``config.finetune`` steps, gates annealed."""
    ppo = PPOConfig.of(
        config, steps=config.finetune, lr=config.finetune_lr, temperature=config.finetune_temperature, entropy=config.finetune_entropy
    )
    return finetune(task, tree.root, ppo, evaluations=config.finetune_evals, default_scale=config.default_scale, progress=progress)


def polish_tree(task: Task, config: SynthConfig, tree: Tree, progress=None) -> PolishResult:
    """The cross-entropy method on the tree's parameters for ``config.polish`` steps."""
    return polish(
        task,
        tree.root,
        config.polish,
        population=config.polish_population,
        episodes=config.polish_episodes,
        sigma=config.polish_sigma,
        seed=config.seed,
        progress=progress,
    )


def prune_and_evaluate(task: Task, config: SynthConfig, tree: Tree) -> tuple[Tree, PruneReport, Score]:
    """The final score — the hard tree ticked by the interpreter over ``eval_episodes``
    episodes from seed 0, as ``btc eval`` runs them — and, counted in the same episodes,
    the tree without the nodes that never ran.  Pruning provably changes no action on a
    counted tick, so the pruned tree scores exactly the same on these episodes."""
    root, report, score = prune(task, tree.root, episodes=config.eval_episodes, seed=0)
    return Tree(tree.name, root), report, score


def run(graph: DerivationGraph, task: Task, config: SynthConfig, progress: Progress | None = None) -> Run:
    """Every stage in order.  ``progress(stage, row)`` is called after every PPO update
    of the search and of fine-tuning, and after every polishing generation."""
    start = time.time()

    def report(stage: str):
        return None if progress is None else (lambda row: progress(stage, row))

    result = search(graph, task, config, report("search"))
    extracted = extract_tree(task, config, result)
    out = Run(task, config, result, extracted, extracted)
    if not result.interrupted and config.finetune > 0:
        out.finetuned = finetune_tree(task, config, extracted, report("finetune"))
        out.tree = Tree(extracted.name, out.finetuned.root)
    if not out.interrupted and config.polish > 0:
        out.polished = polish_tree(task, config, out.tree, report("polish"))
        out.tree = Tree(extracted.name, out.polished.root)
    if not out.interrupted:
        try:
            out.tree, out.pruned, out.score = prune_and_evaluate(task, config, out.tree)
        except KeyboardInterrupt:
            out.stopped = True
    out.seconds = time.time() - start
    return out
