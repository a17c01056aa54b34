"""Fine-tuning: PPO on an extracted tree's node parameters (paper §3.3, last step).

The tree becomes a one-path derivation graph (:func:`~btc.runtime.soft.graph_from_tree`),
so its soft model starts from exactly the tree's parameters — the search's θ — and has no
architecture weights.  PPO (:class:`~btc.runtime.ppo.PPOTrainer`, ω and θ stepped together
since there is no ω) trains it while the gate temperature is annealed geometrically from
``config.temperature`` towards ``final_temperature``: at a low temperature the soft
semantics is the tick interpreter's, so what is trained approaches the hard tree.  The
temperature changes only between PPO updates, so each update's rollout and its loss see
the same policy.

At checkpoints over the run the hard tree with the current parameters is scored with the
tick interpreter over ``eval_episodes`` episodes; the tree as it came in is scored first.
The best of them on those episodes is the likeliest to have been lucky there (of ten
candidates within their noise of each other, the maximum is biased upwards), so at the
end the best :data:`FINALISTS` are scored again on as many fresh episodes, and the best
over both sets is kept — where that costs at most :data:`RESCORE_SHARE` of the budget, which PPO then leaves
for it; elsewhere the best on the selection episodes is kept.  Either way fine-tuning
never returns a tree that did worse than its input on the episodes both were judged on.

``evaluations = N`` scores the hard tree N times (every n_updates // N updates, and
after the last).  ``evaluations = 0`` (the default) adapts to what an evaluation costs: of
:data:`AUTO_EVALUATIONS` evenly spaced checkpoints it scores those at which the selection
episodes, this one included, stay within :data:`AUTO_SHARE` of the steps used so far, and
always the last (the end of the annealing, the tree nearest the soft model's).  Where
episodes are short beside the run (Pendulum's 200 steps in 170,000) that is all ten; where a good tree's episodes take
thousands of steps (CartPole's 500, InvertedDoublePendulum's 1000) a fixed count would
spend the budget on evaluations and stop PPO before the annealing ends.  Those episodes are
environment steps too: they count towards ``config.steps``, and PPO stops when the two
together reach it.  An evaluation never passes the budget: one that the budget ends inside
is dropped unfinished and its tree is not judged (when that is the input tree's, there is
no room to train and the input tree is returned).  Selection episodes start from seeds ``eval_seed + i``, by default far
from the seeds a final 1000-episode evaluation uses (0, 1, …), so the final score is not
the one the selection was made on.  Ctrl-C stops training and returns the best tree so far.
With a checkpoint, the trainer and the selection so far are saved every ``checkpoint.every``
updates and the result when it ends; a checkpoint that holds them is resumed from.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch

from ..evaluate import Score, pooled, run_episodes
from ..tick import TreePolicy
from .checkpoint import Checkpoint, score_of, score_state
from .finite import NonFinite
from .ppo import PPOConfig, PPOTrainer
from .soft import SoftGraph, graph_from_tree, tree_of


@dataclass
class FinetuneResult:
    root: object  # the best hard tree found (the input tree if nothing beat it)
    score: Score  # its selection score
    initial: Score  # the input tree's selection score
    env_steps: int  # PPO's steps plus the selection episodes' steps
    history: list = field(default_factory=list)  # one dict per update
    interrupted: bool = False
    selection_steps: int = 0
    failure: NonFinite | None = None  # what stopped it, when a value went non-finite
    finalists: list = field(default_factory=list)  # the re-scored finalists' scores over both sets (empty: none were)


FINAL_TEMPERATURE = 0.01  # the gate temperature fine-tuning anneals to
AUTO_EVALUATIONS = 10  # checkpoints of evaluations = 0 (one every tenth of the run)
AUTO_SHARE = 0.2  # ... each skipped that would take the selection episodes past this share of the steps so far
FINALISTS = 3  # at the end the three best trees (the input tree among the candidates) ...
RESCORE_SEED = 100_000  # ... are scored again on eval_episodes fresh episodes from eval_seed + RESCORE_SEED ...
RESCORE_SHARE = 0.2  # ... where that takes at most this share of the budget


def temperature_at(frac: float, start: float, end: float) -> float:
    """Geometric annealing: ``start`` at frac = 0, ``end`` at frac = 1."""
    return start * (end / start) ** min(max(frac, 0.0), 1.0)


def finetune(
    task,
    root,
    config: PPOConfig,
    final_temperature: float = FINAL_TEMPERATURE,
    evaluations: int = 0,
    eval_episodes: int = 10,
    eval_seed: int = 1_000_000,
    default_scale: float = 1.0,
    action_temperature: float = 1.0,
    progress=None,
    initial: Score | None = None,
    checkpoint: Checkpoint | None = None,
    log_std: torch.Tensor | None = None,
) -> FinetuneResult:
    """Fine-tune ``root``'s parameters for ``config.steps`` environment steps.
    ``progress(row, now)`` is called after every update with that update's history row;
    ``now()`` is the tree with the parameters as they are.
    ``initial``: the input tree's score on the selection episodes, where the caller has
    it already (its steps are then not this stage's).  ``action_temperature``: discrete
    actions are sampled from softmax(logits / it) throughout (the search's last).
    ``log_std``: continuous actions' log-std to start from (the search's learned one;
    default ``config.log_std`` in every dimension)."""
    graph = graph_from_tree(root)
    config = dataclasses.replace(config, alternate=0)
    model = SoftGraph(graph, task, config.temperature, seed=config.seed, log_std=config.log_std, default_scale=default_scale)
    model.action_temperature = action_temperature
    if log_std is not None and model.log_std.numel():
        with torch.no_grad():
            model.log_std.copy_(log_std)
    trainer = PPOTrainer(graph, task, config, model=model)
    n_updates = max(1, config.steps // (config.envs * config.rollout))
    eval_every = max(1, n_updates // (evaluations or AUTO_EVALUATIONS))
    selection = cost = 0  # steps of all selection episodes so far, and of the last evaluation

    def evaluate(tree, used: int) -> Score:
        """The hard tree over the selection episodes, within what the budget has left."""
        nonlocal selection, cost
        score = run_episodes(TreePolicy(task, tree), task, episodes=eval_episodes, seed=eval_seed, max_steps=config.steps - used)
        cost = score.steps
        selection += cost
        return score

    saved = checkpoint.saved.get("finetune") if checkpoint is not None else None
    best_state = None  # the parameters of the best tree so far (None: the input tree)
    if saved is not None:
        initial, best = score_of(saved["initial"]), score_of(saved["best"])
        selection, cost, steps = saved["selection"], saved["cost"], saved["steps"]
        history = list(saved["history"])
        best_state = saved["best_state"]
    elif initial is None:
        initial = evaluate(root, 0)
    else:
        cost = initial.steps  # what an evaluation costs, for the budget checks below
    if saved is None:
        best, history, steps = initial, [], 0
        judged = []  # (score, parameters) of every candidate judged, in order
    else:
        judged = [(score_of(score), params) for score, params in saved["judged"]]

    start_state = {k: v.detach().clone() for k, v in model.state_dict().items()}  # the input tree's

    def same(a: dict | None, b: dict | None) -> bool:
        """The same tree: the same θ (the log-std and ω do not make the hard tree)."""
        a, b = a or start_state, b or start_state
        return all(torch.equal(a[k], b[k]) for k in a if k.startswith("theta."))

    def finalists() -> list:
        """The best trees by selection score (the input tree, parameters None, among the
        candidates), each tree once."""
        group: list = []
        for c in sorted([(initial, None), *judged], key=lambda c: -c[0].mean):  # stable: ties keep the earlier
            if len(group) < FINALISTS and not any(same(c[1], g[1]) for g in group):
                group.append(c)
        return group

    def held(cost: int) -> int:
        """The steps to hold back for scoring the finalists again should a candidate of
        this cost join them (the costliest of the finalists so far and it); 0 where that
        would pass RESCORE_SHARE of the budget."""
        costs = sorted([*(c[0].steps for c in finalists()), cost], reverse=True)
        need = sum(costs[:FINALISTS])
        return need if need <= RESCORE_SHARE * config.steps else 0

    interrupted, failure = False, None
    batch = config.envs * config.rollout

    def state(trainer_state: dict | None) -> dict:
        return {
            "trainer": trainer_state,
            "initial": score_state(initial),
            "best": score_state(best),
            "best_state": best_state,
            "selection": selection,
            "cost": cost,
            "steps": steps,
            "history": history,
            "judged": [(score_state(score), params) for score, params in judged],
        }

    rescored: list = []

    def rescore(group: list) -> tuple:
        """Each finalist on fresh episodes too; the one best over both sets, whose score
        is then its mean over both (the selection episodes alone favour the luckiest)."""
        nonlocal selection
        pooled_scores = []
        for score, params in group:
            if params is None:
                tree = root
            else:
                model.load_state_dict(params)
                tree = tree_of(graph, model)
            fresh = run_episodes(
                TreePolicy(task, tree),
                task,
                episodes=eval_episodes,
                seed=eval_seed + RESCORE_SEED,
                max_steps=config.steps - steps - selection,
            )
            selection += fresh.steps
            if fresh.episodes < eval_episodes:
                return group[0]  # the budget ended inside it: the selection episodes decide
            pooled_scores.append(pooled([score, fresh]))
        pick = max(range(len(group)), key=lambda i: (pooled_scores[i].mean, -i))  # ties keep the earlier
        rescored.extend(pooled_scores)
        return pooled_scores[pick], group[pick][1]

    try:
        # the budget must hold the input tree's evaluation, then an update and its evaluation
        go = initial.episodes == eval_episodes and selection + batch + cost <= config.steps
        if saved is not None:
            go = saved["trainer"] is not None  # None: fine-tuning had ended
        if go:
            for update in trainer.run(resume=None if saved is None else saved["trainer"]):
                steps = update.step
                hold = held(cost)  # for the final re-scoring
                room = steps + selection + cost + hold <= config.steps  # for an evaluation now, if it costs what the last did
                more = room and steps + selection + batch + cost + hold <= config.steps  # for another update and one
                row = {**update.as_dict(), "step": steps + selection, "temperature": model.temperature, "hard_mean": None}
                last = update.update == n_updates or not more
                affordable = evaluations > 0 or selection + cost <= AUTO_SHARE * (steps + selection + cost)
                if room and (last or (update.update % eval_every == 0 and affordable)):
                    candidate = tree_of(graph, model)
                    score = evaluate(candidate, steps + selection)
                    row["step"] = steps + selection
                    if score.episodes < eval_episodes:  # the budget ended inside it: the candidate goes unjudged
                        more = False
                    else:
                        row["hard_mean"] = score.mean
                        judged.append((score, {k: v.detach().clone() for k, v in model.state_dict().items()}))
                model.temperature = temperature_at(update.update / n_updates, config.temperature, final_temperature)
                history.append(row)
                if progress is not None:
                    progress(row, lambda: tree_of(graph, model))
                if not more:
                    break
                if checkpoint is not None and checkpoint.due(update.update):
                    checkpoint.save("finetune", state(trainer.state_dict()))
    except KeyboardInterrupt:
        interrupted = True
    except NonFinite as e:
        e.stage, e.step = "fine-tuning", e.step + selection
        interrupted, failure = True, e
    if interrupted:
        steps = max(steps, trainer.steps)  # a stop inside a rollout: its steps too
    finished = saved is not None and saved["trainer"] is None  # resumed after it had ended: its choice is saved
    if judged and not finished:
        group = finalists()
        affordable = sum(c[0].steps for c in group) <= RESCORE_SHARE * config.steps
        if interrupted or len(group) == 1 or not affordable:  # Ctrl-C: the selection episodes as they stand
            best, best_state = group[0]
        else:
            best, best_state = rescore(group)
    if checkpoint is not None and not interrupted:
        checkpoint.save("finetune", state(None))
    best_root = root
    if best_state is not None:
        model.load_state_dict(best_state)
        best_root = tree_of(graph, model)
    return FinetuneResult(best_root, best, initial, steps + selection, history, interrupted, selection, failure, rescored)
