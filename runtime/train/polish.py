"""Polishing: a derivative-free search over a discrete tree's parameters, scored by the
hard tree itself (the last training stage of ``btc synth``).

Search and fine-tuning follow gradients of the *soft* model; what is finally scored is
the *hard* tree, and a tree's return as a function of its parameters is piecewise
constant (a condition flips, an argmax changes), so gradients say nothing about a
threshold that sits in the wrong place or about a sparse reward that no soft rollout
reached.  Polishing is the cross-entropy method (CEM) on the flat vector of every leaf's
parameters: each generation samples a population around the current mean, scores every
candidate tree with the tick interpreter on the same few episodes (common random
numbers, so candidates are compared on equal terms), and refits the mean and the
per-coordinate spread to the best quarter.  Every episode counts towards the stage's
step budget.

The search runs in *normalised* coordinates: parameter j of a leaf moves by
``scale_j · z_j``, where ``scale_j`` makes a unit step in z change the leaf's output by
about its natural size — the spread of a condition's score, the half-range of a
continuous action, the spread of discrete logits — on states the incoming tree visits.
The derivative of the output with respect to each parameter is measured by finite
differences of the node's own body (any node written in the language), so an affine
condition over a position in [-1.2, 0.6] and a velocity in [-0.07, 0.07] gets steps that
move both terms alike: what input normalisation would give, without touching the inputs.

The incoming tree is the first candidate of the first generation, and the result is the
best of the incoming tree, the best candidate seen, the best of the generations' means
(each generation scores its mean as its first candidate) and the final mean, chosen on
``validation_episodes`` further episodes (by default three times a candidate's, and up to
30 where the budget has room left; seeds far from the final evaluation's 0, 1, …):
polishing never returns a tree that did worse than its input there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..batch import run_population
from ..evaluate import Score, pooled, run_episodes
from ..expr import evaluate
from ..tick import TreePolicy, batchable
from ..tree import CONTROL, Leaf, leaves

SELECTION_SEED = 2_000_000  # generation g's episodes start at SELECTION_SEED + 1000 · g
VALIDATION_SEED = 3_000_000
FINALISTS = 4  # the input tree, the best candidate, the best generation mean, the last mean
MAX_VALIDATION = 30  # validation episodes per finalist when the budget has room for them
SAMPLE_TICKS = 200  # states per leaf for measuring the parameters' effect
SMOOTH = 0.5  # the spread moves half-way to the elite's each generation (it collapses too soon at 0)
WIDEN, MAX_SPREAD = 1.5, 4.0  # a generation with no signal widens the spread, up to 4 σ


@dataclass
class PolishResult:
    root: object  # the chosen tree (the input tree if nothing beat it)
    score: Score | None  # its validation score (None: no generation ran)
    initial: Score | None  # the input tree's validation score
    env_steps: int
    history: list = field(default_factory=list)  # one dict per generation
    interrupted: bool = False


@dataclass(frozen=True)
class Slot:
    """One parameter array of one leaf, at ``vector[start:stop]``."""

    leaf: int  # index of the leaf in tick order
    name: str
    shape: tuple
    start: int
    stop: int


def parameter_slots(root) -> tuple:
    """The tree's parameters as (slots, flat float64 vector), leaves in tick order."""
    slots, parts, at = [], [], 0
    for i, leaf in enumerate(leaves(root)):
        for name, value in leaf.params.items():
            value = np.asarray(value, dtype=np.float64)
            slots.append(Slot(i, name, value.shape, at, at + value.size))
            parts.append(value.ravel())
            at += value.size
    return slots, (np.concatenate(parts) if parts else np.zeros(0))


def with_parameters(root, slots, vector):
    """A copy of ``root`` whose leaves carry the parameters in ``vector``."""
    new_params: dict = {}
    for s in slots:
        new_params.setdefault(s.leaf, {})[s.name] = vector[s.start : s.stop].reshape(s.shape).copy()
    counter = iter(range(1 << 62))

    def copy(node):
        if isinstance(node, CONTROL):
            return type(node)([copy(c) for c in node.children])
        i = next(counter)
        return Leaf(node.node, node.args, {**node.params, **new_params.get(i, {})})

    return copy(root)


# ---- how much each parameter moves its leaf's output -----------------------------------


def visited_samples(task, root, episodes: int, seed: int, max_steps: int | None = None):
    """Every leaf's (arguments, history) on the ticks of ``episodes`` episodes of the tree,
    whether or not the leaf ran in the tick (arguments and history depend on the inputs
    only), ``max_steps`` steps at most.  Returns (samples per leaf in tick order,
    environment steps used)."""
    from ..features import HistoryFeatures

    probe = leaves(root)
    policy = TreePolicy(task, root)
    features = HistoryFeatures([(leaf.node, leaf.args) for leaf in probe])
    samples: list[list[tuple[dict, dict]]] = [[] for _ in probe]  # (args, history) per tick
    env = task.make_env()
    steps = 0
    try:
        for e in range(episodes):
            obs, _ = env.reset(seed=seed + e)
            policy.reset()
            features.reset()
            done = False
            while not done and (max_steps is None or steps < max_steps):
                inputs = task.input_values(obs)
                history = features.step(inputs)
                for i, leaf in enumerate(probe):
                    args = {name: evaluate(x, inputs) for name, x in leaf.args.items()}
                    samples[i].append((args, {slot: v for (s, slot), v in history.items() if s == i}))
                obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                steps += 1
                done = terminated or truncated
    finally:
        env.close()
    rng = np.random.default_rng(0)
    for i, s in enumerate(samples):
        if len(s) > SAMPLE_TICKS:
            keep = np.sort(rng.choice(len(s), SAMPLE_TICKS, replace=False))
            samples[i] = [s[k] for k in keep]
    return samples, steps


def output_size(task, kind: str, outputs: np.ndarray) -> float:
    """The natural size of a leaf's output: what a unit step in z should move it by."""
    space = task.action
    if kind == "action" and not space.discrete and space.low is not None and space.high is not None:
        half = (np.asarray(space.high, dtype=np.float64) - np.asarray(space.low, dtype=np.float64)) / 2
        if np.all(np.isfinite(half)) and np.all(half > 0):
            return float(np.mean(half))
    if kind == "action":  # discrete logits: only their differences matter
        outputs = outputs - outputs.mean(axis=-1, keepdims=True)
    rms = float(np.sqrt(np.mean(np.square(outputs)))) if outputs.size else 0.0
    return rms if rms > 1e-8 else 1.0


def parameter_scales(task, root, slots, vector, samples) -> np.ndarray:
    """``scale_j``: the step of parameter j that moves its leaf's output by the output's
    natural size, from the RMS finite-difference derivative over the visited states."""
    scales = np.ones_like(vector)
    for i, leaf in enumerate(leaves(root)):
        mine = [s for s in slots if s.leaf == i]
        if not mine or not samples[i]:
            continue
        params = {k: np.asarray(v, dtype=np.float64) for k, v in leaf.params.items()}

        def outputs(p):
            return np.stack([np.atleast_1d(np.asarray(leaf.node.evaluate(a, p, h), dtype=np.float64)) for a, h in samples[i]])

        base = outputs(params)
        size = output_size(task, leaf.kind, base)
        for s in mine:
            flat = params[s.name].ravel()
            for j in range(flat.size):
                h = 1e-4 * max(1.0, abs(flat[j]))
                bumped = flat.copy()
                bumped[j] += h
                delta = (outputs({**params, s.name: bumped.reshape(s.shape)}) - base) / h
                if leaf.kind == "action" and task.action.discrete:
                    delta = delta - delta.mean(axis=-1, keepdims=True)
                rms = float(np.sqrt(np.mean(np.square(delta))))
                scales[s.start + j] = size / rms if rms > 1e-12 else size
    return scales


# ---- the cross-entropy method ----------------------------------------------------------


def polish(
    task,
    root,
    steps: int,
    population: int = 16,
    episodes: int = 3,
    sigma: float = 0.5,
    elite: float = 0.25,
    validation_episodes: int | None = None,
    seed: int = 0,
    progress=None,
    batch: bool = True,
) -> PolishResult:
    """CEM over ``root``'s parameters within ``steps`` environment steps, every episode
    counted: measuring the scales, the generations and the validation.  ``progress(row,
    now)`` is called after every generation; ``now()`` is its best candidate so far (by
    its generation's episodes).  A generation's candidates run side by side (the
    same scores as one at a time, which ``batch=False`` asks for)."""
    start = time.perf_counter()
    rng = np.random.default_rng([seed, 3])
    validation_episodes = validation_episodes or 3 * episodes
    slots, theta0 = parameter_slots(root)
    used = 0

    batched = batch and batchable(task, root)

    def score_all(trees: list, n: int, first_seed: int) -> list:
        """Every tree's score on the same episodes, all ticked side by side (the same
        scores as one at a time); the caller counts their steps."""
        if batched:
            return run_population(task, trees, n, first_seed)
        return [run_episodes(TreePolicy(task, t), task, episodes=n, seed=first_seed) for t in trees]

    history: list = []
    interrupted = False
    best_z, best_mean = np.zeros_like(theta0), -np.inf  # the best candidate seen
    centre_z, centre_mean = np.zeros_like(theta0), -np.inf  # the best generation mean (candidate 0)
    mean = np.zeros_like(theta0)
    scales = np.ones_like(theta0)
    try:
        samples, probe_steps = visited_samples(task, root, 1, VALIDATION_SEED + 500_000, max_steps=steps)  # the budget pays for it
        used += probe_steps
        scales = parameter_scales(task, root, slots, theta0, samples)
        spread = np.full_like(theta0, sigma)
        episode_len = longest = probe_steps  # a generation's mean episode, the longest one seen
        reserve = FINALISTS * validation_episodes * longest
        generation = 0
        while theta0.size and probe_steps < steps and used + population * episodes * episode_len + reserve <= steps:
            first = SELECTION_SEED + 1000 * generation
            zs = mean + spread * rng.standard_normal((population, theta0.size))
            zs[0] = mean  # the current mean competes too (the input tree in generation 0)
            results = []
            if used + episodes * longest + reserve <= steps:
                candidates = [with_parameters(root, slots, theta0 + scales * z) for z in zs]
                # the budget is checked before each candidate, in order, as if they ran one by one
                for result in score_all(candidates, episodes, first):
                    if used + episodes * longest + reserve > steps:
                        break  # the budget ends inside this generation: it is dropped unfinished
                    results.append(result)
                    used += result.steps
                    longest = max(longest, *result.simulated_lengths)
                    reserve = FINALISTS * validation_episodes * longest
            if len(results) < population:
                break
            means = np.array([r.mean for r in results])
            episode_len = max(1, int(np.mean([n for r in results for n in r.simulated_lengths])))
            top = int(np.argmax(means))
            if means[top] > best_mean:
                best_z, best_mean = zs[top].copy(), float(means[top])
            if means[0] > centre_mean:
                centre_z, centre_mean = zs[0].copy(), float(means[0])
            if np.ptp(means) > 0:
                n_elite = max(2, int(round(elite * population)))
                order = np.argsort(-means, kind="stable")[:n_elite]
                mean = zs[order].mean(axis=0)
                spread = np.maximum(SMOOTH * spread + (1 - SMOOTH) * zs[order].std(axis=0), 0.02 * sigma)
            else:  # all equal (a sparse reward not reached): search wider around the same mean
                spread = np.minimum(WIDEN * spread, MAX_SPREAD * sigma)
            row = {
                "generation": generation,
                "step": used,
                "mean_return": float(means.mean()),
                "best_return": float(means[top]),
                "spread": float(spread.mean()),
                "seconds": time.perf_counter() - start,
                "finished": tuple(ret for r in results for ret in r.returns),  # every candidate's episodes, in order
            }
            history.append(row)
            if progress is not None:
                progress(row, lambda: with_parameters(root, slots, theta0 + scales * best_z))
            generation += 1
    except KeyboardInterrupt:
        interrupted = True

    if not history:  # no generation fitted in the budget (or Ctrl-C came first)
        return PolishResult(root, None, None, used, history, interrupted)
    finalists = [np.zeros_like(theta0)]
    for z in (best_z, centre_z, mean):
        if not any(np.array_equal(z, f) for f in finalists):
            finalists.append(z)
    trees = [with_parameters(root, slots, theta0 + scales * z) if i else root for i, z in enumerate(finalists)]
    episodes_of: list[list[Score]] = [[] for _ in trees]
    try:  # the reserve holds validation_episodes rounds; what the budget has left buys more
        for e in range(max(validation_episodes, MAX_VALIDATION)):
            if e >= validation_episodes and used + len(trees) * longest > steps:
                break
            for i, result in enumerate(score_all(trees, 1, VALIDATION_SEED + e)):
                episodes_of[i].append(result)
                used += result.steps
    except KeyboardInterrupt:
        return PolishResult(root, None, None, used, history, True)
    rounds = min(len(runs) for runs in episodes_of)
    scores = [pooled(runs[:rounds]) for runs in episodes_of]
    pick = max(range(len(trees)), key=lambda i: (scores[i].mean, -i))  # ties keep the input tree
    return PolishResult(trees[pick], scores[pick], scores[0], used, history, interrupted)
