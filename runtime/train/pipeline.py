"""The synthesis pipeline on runtime formats: a derivation graph and a task in, a scored
discrete tree out.

    search (PPO over ω and θ; on a finite observation, Q-learning and ω, θ fitted to
    its table) → extract (Algorithm 1, or greedy)
    → distill (the tree fitted to the soft policy; continuous actions)
    → fine-tune (PPO on the tree, T → 0) → polish (CEM on the tree's parameters, scored
    by the hard tree) → prune (drop nodes that never run) → evaluate (hard tree)

Search trains the soft derivation graph (:mod:`.soft`) with PPO (:mod:`.ppo`), or fits it
to a Q-table where the observation is finite (:mod:`.tabular`);
extraction (:mod:`.extract`) turns ω and θ into one tree; distillation (:mod:`.distill`)
fits its parameters to act as the soft policy, the hard tree choosing between the two;
fine-tuning (:mod:`.finetune`)
trains its parameters while the gate temperature anneals; polishing (:mod:`.polish`)
searches them without gradients; pruning (:mod:`.prune`) drops what never ran.  The final
score is the hard tree's, ticked by the interpreter.  Ctrl-C during a training stage ends
it, and the pipeline goes straight to the end with the best tree so far.  With a
:class:`~.checkpoint.Checkpoint` the search and fine-tuning save where they are as they go,
and a run given a loaded one goes on from there (:mod:`.checkpoint`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from ..evaluate import Score, run_episodes
from ..graph import DerivationGraph
from ..task import Task
from ..tick import TreePolicy
from ..tree import Tree, structure
from .checkpoint import Checkpoint
from .config import Extract, SynthConfig
from .distill import Distilled, distill
from .extract import acts_one_way, extract, greedy_with_condition, has_condition, probabilities, reads_input, weights_of
from .finetune import FINAL_TEMPERATURE, FinetuneResult, finetune, temperature_at
from .finite import NonFinite
from .polish import PolishResult, polish
from .ppo import PPOConfig, PPOTrainer, Rollouts
from .prune import PruneReport, prune
from .soft import SoftGraph, tree_of
from .tabular import Stopped, applies, fit_graph, progress_row, q_learning, share_text

Progress = Callable[[str, dict], None]  # (stage, row) after every update or generation, and final episode
Anytime = Callable[[str, dict, Callable[[], Tree]], None]  # (stage, row, the stage's tree now), likewise


@dataclass
class StageReport:
    """How one stage ended: its policy's score, soft (the search's training return, from
    a stochastic policy) or hard (the tree ticked by the interpreter), and what it did with
    its input."""

    stage: str  # "search", "extract", "finetune", "polish", "final"
    soft: float | None = None  # the search's mean training return at its end
    hard: Score | None = None  # the stage's tree, ticked by the interpreter
    note: str = ""  # e.g. "kept the extracted tree: no evaluation beat it"

    def line(self) -> str:
        parts = [f"{self.stage:>8}:"]
        if self.soft is not None:
            parts.append(f"soft policy {self.soft:.2f} (training return)")
        elif self.stage == "search":
            parts.append("no training episode ended")
        if self.hard is not None and self.hard.episodes:
            parts.append(f"hard tree {self.hard.mean:.2f} ± {self.hard.std:.2f} over {self.hard.episodes} episodes")
        elif self.hard is not None:
            parts.append("hard tree not scored: the budget ended inside its first episodes")
        if self.note:
            parts.append(f"— {self.note}")
        return " ".join(parts)


@dataclass
class SearchResult:
    graph: DerivationGraph
    model: SoftGraph  # with the kept ω, θ
    history: list = field(default_factory=list)  # one dict per PPO update
    env_steps: int = 0
    seconds: float = 0.0
    interrupted: bool = False
    # the parameters the search ended with, and the best by recent training return
    states: dict = field(default_factory=dict)
    failure: NonFinite | None = None  # what stopped it, when a value went non-finite
    informed: bool = True  # did some step tell the actions apart (a termination, or a reward unlike the first)?
    rollouts: Rollouts | None = None  # the states of the last rollouts (kept for distill = 1)
    note: str = ""  # what the search's report adds (the tabular search: its table and fit)


@dataclass
class Extraction:
    """The tree extraction kept, its score on the selection episodes (None when it was
    not scored), the steps those episodes took, and every candidate's score."""

    tree: Tree
    score: Score | None = None
    env_steps: int = 0
    candidates: list = field(default_factory=list)  # (label, Score) in the order tried
    distilled: Distilled | None = None  # the fit to the search's policy, where distill = 1 ran
    note: str = ""  # how the kept tree was chosen, where candidates' best mean does not say it


@dataclass
class Run:
    """Each stage's result, the final tree and its hard-tree score."""

    task: Task
    config: SynthConfig
    search: SearchResult
    extracted: Tree
    tree: Tree
    extraction: Extraction | None = None
    finetuned: FinetuneResult | None = None  # None when fine-tuning did not run
    polished: PolishResult | None = None  # None when polishing did not run
    pruned: PruneReport | None = None
    score: Score | None = None  # the final tree's; None when interrupted
    stages: list[StageReport] = field(default_factory=list)
    seconds: float = 0.0
    stopped: bool = False  # Ctrl-C during the final evaluation

    @property
    def env_steps(self) -> int:
        """Training environment steps: search, extraction's selection, fine-tuning and polishing."""
        return self.search.env_steps + sum(stage.env_steps for stage in (self.extraction, self.finetuned, self.polished) if stage)

    @property
    def interrupted(self) -> bool:
        """Ctrl-C, SIGTERM or a non-finite value stopped a stage: the tree is the best so far."""
        stages = (self.search, self.finetuned, self.polished)
        return self.stopped or any(stage.interrupted for stage in stages if stage)

    @property
    def failure(self) -> NonFinite | None:
        """The non-finite value that stopped a stage, if one did."""
        return self.search.failure or (self.finetuned.failure if self.finetuned else None)


def search(
    graph: DerivationGraph,
    task: Task,
    config: SynthConfig,
    progress: Callable[[dict, Callable[[], object]], None] | None = None,
    checkpoint: Checkpoint | None = None,
    fit_progress: Callable[[dict], None] | None = None,
) -> SearchResult:
    """Train the derivation graph with PPO for ``config.search`` environment steps.
    ``progress(row, now)`` is called after every update, ``now()`` giving the tree the
    ``extract`` setting takes from the parameters as they are.  Ctrl-C stops the search; the result
    then holds the best parameters so far (by recent mean return).  ``checkpoint``: saved
    every ``checkpoint.every`` updates, and resumed from where it holds a search.
    ``fit_progress(row)``: the tabular search's fit, as it goes (:func:`.tabular.fit_graph`)."""
    if config.tabular and applies(task) and not any(s.node.histories for s in graph.sites):
        return tabular_search(graph, task, config, progress, checkpoint, fit_progress)
    ppo = PPOConfig.of(config, keep_states=DISTILL_STATES if may_distill(task, config) else 0)
    model = search_model(graph, task, config)
    perturb_nodes(model, {"action": config.action_noise, "condition": config.condition_noise}, config.seed)
    trainer = PPOTrainer(graph, task, ppo, model=model)
    result = SearchResult(graph, trainer.model)
    saved = checkpoint.saved.get("search") if checkpoint is not None else None
    if saved is not None:
        result.history = list(saved["history"])
    updates = max(1, trainer.n_updates)
    start = time.time()
    try:
        for update in trainer.run(resume=None if saved is None else saved["trainer"]):
            row = update.as_dict()
            result.history.append(row)
            result.env_steps = update.step
            fraction = anneal_fraction(config.search_anneal, update.update / updates)
            model.arch_temperature.fill_(fraction)
            model.temperature = config.temperature * fraction
            model.action_temperature = temperature_at(update.update / updates, 1.0, config.action_anneal)
            if progress is not None:
                progress(row, lambda: extract_tree(task, config, result).root)
            if checkpoint is not None and checkpoint.due(update.update):
                checkpoint.save("search", {"trainer": trainer.state_dict(), "history": result.history})
    except KeyboardInterrupt:
        result.interrupted = True
    except NonFinite as e:
        e.stage = "the search"
        result.interrupted, result.failure = True, e
    result.env_steps = trainer.steps  # after a stop inside a rollout, more than the last update's
    result.informed = trainer.informed
    result.rollouts = trainer.rollouts()
    result.states["final"] = {k: v.detach().clone() for k, v in trainer.model.state_dict().items()}
    if trainer.best is not None:
        result.states["best"] = trainer.best
        trainer.model.load_state_dict(trainer.best, strict=False)
    result.seconds = time.time() - start
    if checkpoint is not None and not result.interrupted:
        save_searched(checkpoint, result)
    return result


def save_searched(checkpoint: Checkpoint, result: SearchResult) -> None:
    """The search's result, as :func:`searched` restores it (the search's own checkpoint dropped)."""
    state = {
        "states": result.states,
        "history": result.history,
        "env_steps": result.env_steps,
        "temperature": result.model.temperature,
        "informed": result.informed,
        "rollouts": None if result.rollouts is None else result.rollouts.state_dict(),
        "note": result.note,
    }
    checkpoint.save("searched", state, drop=("search",))


def tabular_search(
    graph: DerivationGraph,
    task: Task,
    config: SynthConfig,
    progress: Callable[[dict, Callable[[], object]], None] | None = None,
    checkpoint: Checkpoint | None = None,
    fit_progress: Callable[[dict], None] | None = None,
) -> SearchResult:
    """``tabular = 1`` on a finite observation space (:mod:`.tabular`): Q-learning for
    the search's steps, then ω and θ fitted to the table's greedy actions.  The progress
    rows are Q-learning's (its ε-greedy training returns); Ctrl-C ends Q-learning, and
    the graph is fitted to the table so far (Ctrl-C in the fit keeps its best so far)."""
    if checkpoint is not None and "searched" in checkpoint.saved:
        return searched(graph, task, config, checkpoint.saved["searched"])
    model = search_model(graph, task, config)
    result = SearchResult(graph, model)
    start = time.time()
    entropy = float(model.arch_entropy().detach())  # ω stays uniform while Q-learning runs

    def row_of(update) -> dict:
        return {**update.as_dict(), "arch_entropy": entropy}

    def report(update) -> None:
        result.history.append(row_of(update))
        result.env_steps = update.step
        if progress is not None:
            progress(result.history[-1], lambda: extract_tree(task, config, result).root)

    try:
        table = q_learning(task, config.search, config.gamma, config.seed, report)
    except Stopped as stop:
        table, result.interrupted = stop.table, True
    if not result.history or result.history[-1]["step"] != table.steps:  # the steps after the last report
        result.history.append(row_of(progress_row(table, len(result.history) + 1, time.time() - start)))
    model, fit = fit_graph(lambda seed: search_model(graph, task, config.replace(seed=seed)), task, table, config.seed, fit_progress)
    result.model = model
    result.interrupted = result.interrupted or fit.interrupted
    result.env_steps = table.steps
    tries = f" (fit {fit.attempts} times from fresh parameters)" if fit.attempts > 1 else ""
    result.note = (
        f"Q-learning over {len(table.q):,} observations ({len(table.returns):,} episodes); the graph fitted to its greedy"
        f" actions on {fit.states:,} of them agrees with it on {share_text(fit.agreement)} of their visits{tries}"
        if fit.states
        else "Q-learning took no step: the graph keeps its initial parameters"
    )
    result.states["final"] = result.states["best"] = {k: v.detach().clone() for k, v in model.state_dict().items()}
    result.seconds = time.time() - start
    if checkpoint is not None and not result.interrupted:
        save_searched(checkpoint, result)
    return result


def search_model(graph: DerivationGraph, task: Task, config: SynthConfig) -> SoftGraph:
    return SoftGraph(graph, task, config.temperature, seed=config.seed, log_std=config.log_std, default_scale=config.default_scale)


def searched(graph: DerivationGraph, task: Task, config: SynthConfig, saved: dict) -> SearchResult:
    """The result of a search that a checkpoint holds, as :func:`search` returned it."""
    model = search_model(graph, task, config)
    model.load_state_dict(saved["states"].get("best", saved["states"]["final"]), strict=False)
    model.temperature = saved["temperature"]
    rollouts = Rollouts.of(saved["rollouts"]) if saved.get("rollouts") is not None else None
    return SearchResult(
        graph,
        model,
        list(saved["history"]),
        saved["env_steps"],
        states=dict(saved["states"]),
        informed=saved.get("informed", True),
        rollouts=rollouts,
        note=saved.get("note", ""),
    )


DISTILL_STATES = 8192  # distill = 1 fits the tree on at least this many of the search's last states


def may_distill(task: Task, config: SynthConfig) -> bool:
    """Whether distillation can run after the search (so the search keeps its last
    rollouts): ``distill = 1``, continuous actions, and a later stage whose budget pays
    for the selection episodes."""
    return bool(config.distill) and not task.action.discrete and (config.finetune or config.polish) > 0


def distilled(task: Task, config: SynthConfig, result: SearchResult, extraction: Extraction, budget: int, extra: int) -> Extraction:
    """``distill = 1``: the extracted tree fitted to the search's soft policy
    (:mod:`.distill`), and where that changed it, both trees scored on the selection
    episodes and the better kept (a tie keeps the tree as extracted): a soft policy is not
    always the better teacher (InvertedDoublePendulum's seed 0 searched to a training
    return of 5955, and its extracted tree scored 8606).  The extracted tree's score is
    fine-tuning's evaluation of its input, where extraction had none; the distilled
    tree's may take ``extra`` steps more, and the rounds in which the tree acts to be
    fitted where it goes a fifth of what is left of ``budget``.  Only for continuous
    actions, and only after a search that some step informed: a soft policy's discrete
    actions are a distribution that a hard tree (an argmax) cannot match — fitting it
    pulled CartPole's conditions towards calibrated probabilities, not towards the
    actions (a seed's tree 475 → 258) — and a search that nothing informed (the sparse
    MountainCar's) has nothing to teach."""
    if not may_distill(task, config) or not result.informed or result.rollouts is None or result.interrupted:
        return extraction
    temperatures = (config.finetune_temperature, FINAL_TEMPERATURE)
    own = (budget - extraction.env_steps) // SELECTION_SHARE  # the steps the tree may act in to be fitted where it goes
    fit = distill(
        task, extraction.tree, result.model, result.rollouts, *temperatures, config.seed, config.default_scale, own, config.distill_rounds
    )
    spent = extraction.env_steps + fit.env_steps
    if fit.tree is extraction.tree:
        return dataclasses.replace(extraction, distilled=fit, env_steps=spent)
    chosen = scored_extraction(task, [("as extracted", extraction.tree), ("distilled", fit.tree)], budget - spent, extra, extraction.score)
    fit.scores = [score for _, score in chosen.candidates]
    fit.kept = chosen.tree is fit.tree
    score = chosen.score if chosen.candidates else extraction.score
    return Extraction(chosen.tree, score, spent + chosen.env_steps, extraction.candidates, fit, extraction.note)


ANNEAL_FROM = 0.5  # the search's first half learns at the starting temperatures


def anneal_fraction(end: float, progress: float) -> float:
    """The temperatures' fraction of their start: 1 through the search's first half, then
    geometric to ``end`` at its end."""
    return end ** min(max((progress - ANNEAL_FROM) / (1 - ANNEAL_FROM), 0.0), 1.0)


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
            for p in model.theta_group(g).values():
                p.add_(torch.as_tensor(rng.normal(0.0, s, p.shape), dtype=p.dtype))


def greedy_tree(task: Task, result: SearchResult) -> Tree:
    """The most likely production at every position, with the trained θ: what the search
    alone stands for (no catch-all, no fine-tuning)."""
    return Tree(task.name, tree_of(result.graph, result.model))


def extract_tree(task: Task, config: SynthConfig, result: SearchResult, search_catch_all: bool = False) -> Tree:
    """The discrete tree the trained graph stands for, by the ``extract`` setting."""
    omega, theta = weights_of(result.model)
    return Tree(task.name, extract(result.graph, omega, theta, task, config.extract, search_catch_all))


def checked_extraction(task: Task, config: SynthConfig, result: SearchResult, budget: int, extra: int) -> Extraction:
    """The ``extract`` tree; where no tick of it reaches a condition, or (discrete
    actions) its conditions route every tick to the same action
    (:func:`~.extract.acts_one_way`), a tree that does neither challenges it on paired
    selection episodes (:func:`paired_challenge`) and replaces it only where ahead beyond
    their noise: greedy extraction's tree where it has conditions
    (Algorithm 1 can drop the search's structure: in ascending order a near-tie of one
    action, the less likely, and a structure that never fails puts the action first,
    where it ends every tick); else, where the ``extract`` tree reads no input at all or
    takes one action on every tick (an open-loop policy, though the soft policy was a
    blend of it and the structures), the
    greedy tree under the root's likeliest production that reaches a condition
    (:func:`~.extract.greedy_with_condition`).  Either may be the better one, so the hard
    tree decides.  With no stage after extraction to pay for the episodes, the
    ``extract`` tree stays."""
    omega, theta = weights_of(result.model)
    plain = Tree(task.name, extract(result.graph, omega, theta, task, config.extract))
    one_way = acts_one_way(plain.root, task)
    if config.extract.method == "greedy" or budget <= 0 or result.interrupted or (has_condition(plain.root) and not one_way):
        return Extraction(plain)
    open_loop = one_way or not reads_input(plain.root)
    found = greedy_with_condition(result.graph, omega, theta)
    probs = probabilities(result.graph, omega, 0)
    likeliest = found is not None and found[0] == int(np.argmax(probs))
    if found is None or (not likeliest and not open_loop) or acts_one_way(found[1], task):
        return Extraction(plain)
    k, root = found
    label = "greedy()" if likeliest else f"greedy() under the root's {result.graph.root.productions[k].label} ({probs[k]:.2f})"
    flaw, was = (
        ("takes one action on every tick", "took one action on every tick")
        if has_condition(plain.root)
        else ("runs no condition", "ran no condition")
    )
    return paired_challenge(
        task,
        (f"{config.extract}, which {flaw}", plain),
        (label, Tree(task.name, root)),
        budget,
        extra,
        won=f"{label}: {config.extract} {was}, and this tree was ahead of it by {{margin}}",
        lost=f"{config.extract}, which {flaw}: {label}'s tree {{margin}}, not two standard errors ahead",
    )


def choose_catch_all(task: Task, config: SynthConfig, result: SearchResult, budget: int, extra: int) -> Extraction:
    """``catch_all = 1``: the extracted tree with the default catch-all and with the
    search's (:func:`~.extract.search_catch_all_tree`), each scored on the selection
    episodes where the two differ, the better kept (a tie keeps the default: the two act
    alike wherever the catch-all did not run).  Which one acts better depends on what the
    search's unconditioned action learned (a well-trained controller, or a constant few
    episodes weighted), and the hard tree can tell."""
    plain = extract_tree(task, config, result)
    searched = extract_tree(task, config, result, search_catch_all=True)
    if structure(searched.root) == structure(plain.root):
        return Extraction(plain)
    return scored_extraction(task, [("the default catch-all", plain), ("the search's catch-all", searched)], budget, extra)


def scored_extraction(task: Task, candidates: list, budget: int, extra: int, first: Score | None = None) -> Extraction:
    """Candidates ``(label, tree)`` scored in order on the selection episodes, the best
    kept (ties keep the first).  The first candidate's score is fine-tuning's evaluation of
    its input (``first``, where it has one already); the others may take ``extra`` steps
    more, and all of it no more than ``budget``: a candidate the steps cannot pay for is
    not scored."""
    out = Extraction(candidates[0][1])
    limit, best = budget, None
    for i, (label, tree) in enumerate(candidates):
        if i == 0 and first is not None:
            score = first
        else:
            score = run_episodes(TreePolicy(task, tree.root), task, SELECTION_EPISODES, SELECTION_SEED, max_steps=limit - out.env_steps)
            out.env_steps += score.steps
        if score.episodes < SELECTION_EPISODES:  # the steps ended inside it: unjudged
            break
        limit = min(budget, score.steps + extra) if best is None else limit
        out.candidates.append((label, score))
        if best is None or score.mean > best.mean:
            best, out.tree, out.score = score, tree, score
    return out


SELECTION_EPISODES, SELECTION_SEED = 10, 1_000_000  # fine-tuning's selection episodes
SELECTION_SHARE = 5  # extraction's further candidates take at most 1/5 of the next stage's budget
THRESHOLDS = (0.2, 0.3, 0.5)  # the wider λ that select_extraction also tries for fallback extraction


def select_extraction(task: Task, config: SynthConfig, result: SearchResult, budget: int, extra: int) -> Extraction:
    """Extraction checked by hard rollouts: the ``extract`` method (for fallback extraction
    also at the wider thresholds λ of :data:`THRESHOLDS`) and greedy extraction, on the
    search's best parameters by training return and on its final ones (where an annealed
    search ends: one tree); each distinct tree is scored on the selection episodes, in
    that order, and the best kept (ties keep the first: the ``extract`` method on the best
    parameters, what extraction takes without selection).  The soft policy's return says
    little about which discrete tree acts as well — a blend of near-tied productions is a
    function no single tree computes, and a production just outside λ may be the half of
    the blend that acts — so the hard tree decides.  The first candidate's score is
    fine-tuning's evaluation of its input; the others may take ``extra`` steps more, and
    all of it no more than ``budget``: a candidate the steps cannot pay for is not scored.
    With ``catch_all = 1`` each method's tree is also a candidate with the search's
    catch-all (:func:`choose_catch_all`)."""
    methods = [config.extract]
    if config.extract.method == "fallback":
        methods += [Extract("fallback", t, config.extract.order) for t in THRESHOLDS if t > config.extract.threshold]
    methods += [Extract("greedy")] if config.extract.method != "greedy" else []
    final = result.states["final"]
    states = ([("best", result.states["best"])] if "best" in result.states else []) + [("final", final)]
    candidates, seen = [], set()
    for label, state in states:
        result.model.load_state_dict(state, strict=False)
        omega, theta = weights_of(result.model)
        for method in methods:
            for searched in (False, True) if config.catch_all else (False,):
                tree = Tree(task.name, extract(result.graph, omega, theta, task, method, searched))
                key = structure(tree.root)
                if key not in seen:
                    seen.add(key)
                    name = f"{method} on the search's {label} parameters" + (", the search's catch-all" if searched else "")
                    candidates.append((name, tree, state))
    out = scored_extraction(task, [(label, tree) for label, tree, _ in candidates], budget, extra)
    state = next(state for _, tree, state in candidates if tree is out.tree)
    result.model.load_state_dict(state, strict=False)
    return out


CHALLENGE_ROUNDS = 4  # the final parameters' tree is judged on at most 4 × 10 paired selection episodes
CHALLENGE_Z = 2.0  # it replaces the best parameters' tree only where it is ahead by two standard errors


def challenge_final(task: Task, config: SynthConfig, result: SearchResult, budget: int, extra: int) -> Extraction:
    """``extract_final = 1``: the ``extract`` tree of the search's final parameters is
    scored against that of its best ones (by training return, the tree extraction takes)
    on the same selection episodes, and replaces it only where it is better beyond their
    noise: the mean of the paired differences above :data:`CHALLENGE_Z` standard errors,
    after 10, 20, … up to :data:`CHALLENGE_ROUNDS` · 10 episodes each (more episodes only
    while the final one is ahead).  A search that ends annealed or past its best soft
    return often ends nearer one tree than at its best (Pendulum's final parameters
    scored better on every seed), but where the two trees are near-equal ten episodes
    cannot tell them apart, and picking by them drew Acrobot's worse tree as often as its
    better one.  The best tree's first ten episodes are fine-tuning's evaluation of its
    input; the other episodes may take ``extra`` steps, and all of it no more than
    ``budget``."""
    incumbent = extract_tree(task, config, result)
    if "best" not in result.states:
        return Extraction(incumbent)
    result.model.load_state_dict(result.states["final"], strict=False)
    challenger = extract_tree(task, config, result)
    result.model.load_state_dict(result.states["best"], strict=False)
    if structure(challenger.root) == structure(incumbent.root):
        return Extraction(incumbent)
    out = paired_challenge(
        task,
        ("the search's best parameters", incumbent),
        ("its final parameters", challenger),
        budget,
        extra,
        won=f"{config.extract} on the search's final parameters: ahead of its best parameters' tree by {{margin}}",
        lost=f"{config.extract} on the search's best parameters: the final parameters' tree {{margin}}, not two standard errors ahead",
    )
    if out.tree is challenger:
        result.model.load_state_dict(result.states["final"], strict=False)
    return out


def paired_challenge(task: Task, first: tuple, second: tuple, budget: int, extra: int, won: str, lost: str) -> Extraction:
    """The challenger ``second`` = (label, tree) against the incumbent ``first`` on the
    same selection episodes, 10 a round for up to :data:`CHALLENGE_ROUNDS` rounds (another
    only while the challenger is ahead); it replaces the incumbent only where the mean of
    the paired differences is above :data:`CHALLENGE_Z` standard errors.  The incumbent's
    first ten episodes are its score (fine-tuning's evaluation of its input); the rest may
    take ``extra`` steps, and all of it no more than ``budget``.  The candidates are both
    trees' first rounds, where one was played, and the note ``won`` or ``lost`` with
    ``{margin}`` filled in."""
    (first_label, incumbent), (second_label, challenger) = first, second
    policies = (TreePolicy(task, incumbent.root), TreePolicy(task, challenger.root))
    out = Extraction(incumbent)
    firsts: list = []
    returns: tuple = ([], [])
    limit, round_steps = budget, 0
    for r in range(CHALLENGE_ROUNDS):
        if out.env_steps + round_steps > limit:  # the next round would likely end unfinished
            break
        scores = []
        for policy in policies:
            score = run_episodes(policy, task, SELECTION_EPISODES, SELECTION_SEED + r * SELECTION_EPISODES, max_steps=limit - out.env_steps)
            out.env_steps += score.steps
            if score.episodes < SELECTION_EPISODES:  # the steps ended inside it
                break
            scores.append(score)
            if not firsts:
                limit = min(budget, score.steps + extra)
        if len(scores) < 2:
            break
        round_steps = sum(score.steps for score in scores)
        if not firsts:
            firsts = scores
            out.score = scores[0]
        for kept, score in zip(returns, scores):
            kept.extend(score.returns)
        diff = np.asarray(returns[1]) - np.asarray(returns[0])
        ahead, error = float(diff.mean()), float(diff.std(ddof=1) / np.sqrt(len(diff)))
        if ahead > CHALLENGE_Z * error:
            out.tree, out.score = challenger, firsts[1]
            break
        if ahead <= 0:
            break
    if firsts:
        out.candidates = [(first_label, firsts[0]), (second_label, firsts[1])]
        margin = f"{ahead:+.2f} ± {error:.2f} over {len(returns[0])} paired episodes"
        out.note = (won if out.tree is challenger else lost).format(margin=margin)
    return out


def finetune_tree(
    task: Task,
    config: SynthConfig,
    tree: Tree,
    progress=None,
    steps: int | None = None,
    initial: Score | None = None,
    checkpoint: Checkpoint | None = None,
    log_std: torch.Tensor | None = None,
) -> FinetuneResult:
    """PPO on the tree's parameters for ``steps`` (default ``config.finetune``) steps, gates
    annealed; ``initial`` is the tree's selection score where it is known; ``log_std``
    the exploration noise to start from (continuous actions; default ``config.log_std``)."""
    ppo = PPOConfig.of(
        config,
        steps=config.finetune if steps is None else steps,
        lr=config.finetune_lr,
        log_std_lr=finetune_log_std_lr(config),
        temperature=config.finetune_temperature,
        entropy=config.finetune_entropy,
    )
    return finetune(
        task,
        tree.root,
        ppo,
        evaluations=config.finetune_evals,
        eval_episodes=SELECTION_EPISODES,
        eval_seed=SELECTION_SEED,
        default_scale=config.default_scale,
        action_temperature=config.action_anneal,
        progress=progress,
        initial=initial,
        checkpoint=checkpoint,
        log_std=log_std,
    )


def finetune_log_std_lr(config: SynthConfig) -> float:
    """Fine-tuning steps the log-std at the fraction of θ's rate the search did
    (``log_std_lr / lr`` of ``finetune_lr``): where the two rates differ, as Pendulum's
    ``lr = 0.03`` against fine-tuning's 0.01, the log-std stepped at each stage's θ rate
    before it had a rate of its own, and a file that sets ``log_std_lr = lr`` trains as
    it did then in both stages."""
    if config.finetune_lr == config.lr or not config.lr:
        return config.log_std_lr
    return config.finetune_lr * (config.log_std_lr / config.lr)


def finetune_noise(result: SearchResult, extraction: Extraction, soft: float | None) -> torch.Tensor | None:
    """The log-std fine-tuning starts from (None: ``log_std``, the search's start).  Where
    the extracted tree, acting deterministically, already scores better than the search's
    noisy policy did (its last training return) by two standard errors of its selection
    episodes' mean, the noise is what was losing returns, and restarting it wide would
    lose more: an InvertedDoublePendulum tree that balances (5,639 ± 2,195 over the
    selection episodes, against 1,495) fell within steps under noise of std 1 in every
    fine-tuning rollout, and kept its input; from the search's learned noise (std 0.26)
    fine-tuning took it to 9,360.  Where the tree is not clearly the better, it may have to
    learn, and fine-tuning explores afresh (Pendulum's tree, -1,111 against the search's
    -927, ended at -254 from the search's noise against -166 afresh; a continuous
    LunarLander tree 3 points ahead of its search, well within its noise, at -75 against
    -1)."""
    score = extraction.score
    if not result.model.log_std.numel() or score is None or soft is None or not score.episodes:
        return None
    ahead = score.mean - 2 * score.std / math.sqrt(score.episodes) > soft
    return result.model.log_std.detach().clone() if ahead else None


def selection_note(extraction: Extraction, config: SynthConfig) -> str:
    """Which extraction the tree came from, of how many scored, and how it was distilled."""
    if extraction.note:
        return extraction.note if extraction.distilled is None else extraction.note + "; " + extraction.distilled.note()
    scores = [s for _, s in extraction.candidates]
    best = max(range(len(scores)), key=lambda i: (scores[i].mean, -i)) if scores else None
    label = extraction.candidates[best][0] if best is not None else str(config.extract)
    label = f"{label}, the best of {len(scores)} scored" if len(scores) > 1 else label
    return label if extraction.distilled is None else label + "; " + extraction.distilled.note()


def polish_tree(task: Task, config: SynthConfig, tree: Tree, progress=None, steps: int | None = None) -> PolishResult:
    """The cross-entropy method on the tree's parameters for ``steps`` (default
    ``config.polish``) steps."""
    return polish(
        task,
        tree.root,
        config.polish if steps is None else steps,
        population=config.polish_population,
        episodes=config.polish_episodes,
        sigma=config.polish_sigma,
        seed=config.seed,
        progress=progress,
    )


PRUNE_EPISODES = 20  # the fewest final episodes that pruning trusts


def prune_and_evaluate(task: Task, config: SynthConfig, tree: Tree, progress: Progress | None = None) -> tuple[Tree, PruneReport, Score]:
    """The final score — the hard tree ticked by the interpreter over ``eval_episodes``
    episodes from seed 0, as ``btc eval`` runs them — and, counted in the same episodes,
    the tree without the nodes that never ran.  Pruning provably changes no action on a
    counted tick, so the pruned tree scores exactly the same on these episodes.  Fewer
    than :data:`PRUNE_EPISODES` episodes prune nothing (Blackjack's 3 ticks in 3 episodes
    dropped every action).  ``progress("final", row)`` as each episode ends: ``episodes``
    (ended so far), ``of`` (all), ``step`` (their steps), ``mean_return`` (theirs) and
    ``seconds`` (since the evaluation began)."""
    began = time.time()

    def ended(returns: list, steps: int) -> None:
        assert progress is not None
        row = {"episodes": len(returns), "of": config.eval_episodes, "step": steps, "mean_return": float(np.mean(returns))}
        progress("final", {**row, "seconds": time.time() - began})

    watch = None if progress is None else ended
    root, report, score = prune(task, tree.root, config.eval_episodes, 0, min_episodes=PRUNE_EPISODES, progress=watch)
    return Tree(tree.name, root), report, score


def finetune_note(tuned: FinetuneResult, extracted: Tree) -> str:
    """What fine-tuning's report says: whether it kept the extracted tree and why, how it
    stopped, or that its finalists were scored again."""
    n = len(tuned.finalists)
    if not tuned.history:
        why = stop_note(tuned)
        why = "interrupted before its first update" if why == "interrupted" else why
        return f"kept the extracted tree: {why or 'its budget could not pay for one update and the evaluation after it'}"
    if tuned.root is extracted.root:
        kept = (
            f"kept the extracted tree: it stayed best when the best {n} were scored again"
            if n
            else "kept the extracted tree: no evaluation beat it"
        )
        stopped = stop_note(tuned)
        return f"{stopped} after {len(tuned.history)} update{'s' * (len(tuned.history) != 1)}; {kept}" if stopped else kept
    again = f"the best of {n}, each scored again on {tuned.finalists[0].episodes // 2} fresh episodes" if n else ""
    return stop_note(tuned) or again


def stop_note(stage) -> str:
    """What a stage's report says of how it stopped, when something stopped it."""
    failure = getattr(stage, "failure", None)
    if failure is not None:
        return f"stopped at step {failure.step:,}: {failure.what}"
    return "interrupted" if stage.interrupted else ""


def search_note(result: SearchResult, config: SynthConfig) -> str:
    """What the search's report says: how it stopped, or that nothing it saw told the
    actions apart (no episode ended but by the time limit, every reward the same), so its
    soft policy learned nothing and the tree after it is the later stages' work."""
    if (note := stop_note(result)) or result.informed:
        return "; ".join(n for n in (result.note, note or resets_note(result, config)) if n)
    what = "ω kept its initial weights" if config.arch_wait else "ω stepped on noise"
    return f"no step told the actions apart (no episode ended, every reward the same): {what}"


def resets_note(result: SearchResult, config: SynthConfig) -> str:
    """Where the PPO search's updates held far fewer transitions than its steps: gymnasium's
    vector environments spend a step on each episode's reset, which no budget counts, so
    a task of episodes a few steps long (Blackjack: two) trains on about half its steps."""
    planned = config.search // (config.envs * config.rollout) * config.envs * config.rollout
    if not planned or result.env_steps >= 0.9 * planned:
        return ""
    return (
        f"its {planned:,} steps held {result.env_steps:,} transitions: the environments spend a step on each "
        "episode's reset, and these episodes are short"
    )


def run(
    graph: DerivationGraph,
    task: Task,
    config: SynthConfig,
    progress: Progress | None = None,
    on_stage: Callable[[StageReport], None] | None = None,
    checkpoint: Checkpoint | None = None,
    anytime: Anytime | None = None,
) -> Run:
    """Every stage in order.  ``progress(stage, row)`` is called after every PPO update
    of the search and of fine-tuning, after every polishing generation and as each
    episode of the final evaluation ends (stage "final", :func:`prune_and_evaluate`) and
    as the tabular search's fit goes (stage "fit", every 100 of its Adam steps), and
    ``anytime(stage, row, tree)`` likewise but for the final evaluation, ``tree()`` building the tree the stage would
    hand on if it stopped there (the search: ``extract`` on its parameters as they are;
    fine-tuning: its tree as it is; polishing: its best candidate so far);
    ``on_stage(report)`` as each stage ends, with its score.  ``checkpoint``: where the
    search and fine-tuning save as they go; what it holds already is not done again."""
    start = time.time()

    def report(stage: str):
        if progress is None and anytime is None:
            return None

        def reported(row: dict, now: Callable[[], object]) -> None:
            if progress is not None:
                progress(stage, row)
            if anytime is not None:
                anytime(stage, row, lambda: Tree(task.name, now()))

        return reported

    if checkpoint is not None and "searched" in checkpoint.saved:
        result = searched(graph, task, config, checkpoint.saved["searched"])
    else:
        fit_progress = None if progress is None else (lambda row: progress("fit", row))
        result = search(graph, task, config, report("search"), checkpoint, fit_progress)
    after = config.finetune or config.polish  # the stage that pays for the selection episodes
    if config.select_extraction and after > 0 and not result.interrupted:
        extraction = select_extraction(task, config, result, after, after // SELECTION_SHARE)
    elif config.catch_all and after > 0 and not result.interrupted:
        extraction = choose_catch_all(task, config, result, after, after // SELECTION_SHARE)
    elif config.extract_final and after > 0 and not result.interrupted:
        extraction = challenge_final(task, config, result, after, after // SELECTION_SHARE)
    else:
        extraction = checked_extraction(task, config, result, after, after // SELECTION_SHARE)
    extraction = distilled(task, config, result, extraction, after, after // SELECTION_SHARE)
    extracted = extraction.tree
    out = Run(task, config, result, extracted, extracted, extraction)

    def ended(stage: StageReport) -> None:
        out.stages.append(stage)
        if on_stage is not None:
            on_stage(stage)

    finite = [r["mean_return"] for r in result.history if r["mean_return"] == r["mean_return"]]
    ended(StageReport("search", soft=finite[-1] if finite else None, note=search_note(result, config)))
    if not result.interrupted and config.finetune > 0:
        steps = config.finetune - extraction.env_steps
        noise = finetune_noise(result, extraction, finite[-1] if finite else None)
        out.finetuned = tuned = finetune_tree(task, config, extracted, report("finetune"), steps, extraction.score, checkpoint, noise)
        out.tree = Tree(extracted.name, tuned.root)
        ended(StageReport("extract", hard=tuned.initial, note=selection_note(extraction, config)))
        ended(StageReport("finetune", hard=tuned.score, note=finetune_note(tuned, extracted)))
    if not out.interrupted and config.polish > 0:
        if out.finetuned is None and (extraction.candidates or extraction.distilled):
            ended(StageReport("extract", hard=extraction.score, note=selection_note(extraction, config)))
        before = out.tree.root
        steps = config.polish - (extraction.env_steps if out.finetuned is None else 0)
        out.polished = polished = polish_tree(task, config, out.tree, report("polish"), steps)
        out.tree = Tree(extracted.name, polished.root)
        kept = ""
        if polished.score is None:
            kept = "kept its input tree: the budget held no generation"
        elif polished.root is before:
            kept = "kept its input tree: no candidate beat it on validation"
        ended(StageReport("polish", hard=polished.score, note=kept or ("interrupted" if polished.interrupted else "")))
    if not out.interrupted:
        try:
            out.tree, out.pruned, out.score = prune_and_evaluate(task, config, out.tree, progress)
            ended(StageReport("final", hard=out.score))
        except KeyboardInterrupt:
            out.stopped = True
    out.seconds = time.time() - start
    return out
