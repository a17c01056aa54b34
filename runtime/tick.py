"""Hard semantics: the tick interpreter (paper appendix A) and a policy built on it.

One environment step is one tick from the root.  Condition nodes return success where
their score is ≥ 0, failure otherwise.  Action nodes return success; the first action
node that runs in a tick decides the tick's action, and a tick that runs none yields the
task's default action.  Sequence ticks its children left to right and stops at the first
that does not succeed; Fallback stops at the first that does not fail; both pass that
child's status up (``running`` included, for nodes that return it).
"""

from __future__ import annotations

import numpy as np

from .features import HistoryFeatures
from .task import RunError
from .tree import Fallback, Leaf, Sequence, Status, leaves


class Tick:
    """What one tick sees: the inputs, the history features, and the action so far."""

    def __init__(self, inputs: dict, history: dict, site_of: dict, strict: bool = False, obs=None):
        self.inputs = inputs
        self.obs = obs  # the observation the inputs were computed from (for a NaN's message)
        self.history = history
        self.site_of = site_of  # id(leaf) -> call-site index
        self.action: np.ndarray | None = None
        self.actor: Leaf | None = None  # the leaf whose value the action is
        self.arg_cache: dict = {}
        self.strict = strict  # a condition's NaN raises (see TreePolicy)

    def leaf_value(self, leaf: Leaf):
        from .expr import evaluate

        key = id(leaf)
        args = self.arg_cache.get(key)
        if args is None:
            args = {name: evaluate(e, self.inputs) for name, e in leaf.args.items()}
            self.arg_cache[key] = args
        site = self.site_of.get(key)
        history = {slot: v for (s, slot), v in self.history.items() if s == site}
        return leaf.node.evaluate(args, leaf.params, history)


def tick(node, t: Tick) -> Status:
    if isinstance(node, Sequence):
        for child in node.children:
            status = tick(child, t)
            if status is not Status.SUCCESS:
                return status
        return Status.SUCCESS
    if isinstance(node, Fallback):
        for child in node.children:
            status = tick(child, t)
            if status is not Status.FAILURE:
                return status
        return Status.FAILURE
    if isinstance(node, Leaf):
        value = t.leaf_value(node)
        if node.kind == "condition":
            score = float(value)
            if score >= 0:
                return Status.SUCCESS
            if t.strict and score != score:
                raise nan_error(node, t.arg_cache[id(node)], t.inputs, t.obs)
            return Status.FAILURE
        if t.action is None:
            t.action = np.asarray(value, dtype=np.float64)
            t.actor = node
        return Status.SUCCESS
    return node.tick(t)  # an extension node type: anything with a tick(Tick) method


def nan_error(leaf: Leaf, args: dict, inputs: dict, obs, row: int | None = None) -> RunError:
    """A leaf that gave NaN (its ``args``' values, the tick's ``inputs`` and observation
    ``obs``; ``row``: in that row of a batch), blamed on the first of: the observation
    (non-finite where an argument is NaN already), an input its expression made
    non-finite from a finite observation, the argument's own expression, the node's body."""
    from .train.finite import kinds

    where = leaf.where if leaf.where is not None else leaf.node.where
    what = f"{leaf.kind} '{leaf.node.name}'"
    obs_finite = _finite(obs)
    bad_args = [name for name, value in args.items() if np.isnan(value).any()]
    if not obs_finite and (bad_args or obs is not None):  # an unknown observation is blamed only for a NaN argument
        got = f"got nan in its argument '{bad_args[0]}'" if bad_args else "gave nan"
        held = "nan" if obs is None else kinds(np.asarray(obs, dtype=np.float64))
        return RunError(f"{what} {got}", f"the observation holds {held}: check the environment and the task's inputs", where, row)
    for name, value in inputs.items():
        value = np.asarray(value, dtype=np.float64)
        if obs_finite and not np.isfinite(value).all():
            got = f"got nan in its argument '{bad_args[0]}'" if bad_args else "gave nan"
            return RunError(
                f"{what} {got}",
                f"input '{name}' is {kinds(value)} there, from a finite observation: check its expression in the task "
                "for a log or sqrt of a negative number, a division by zero or an exp that overflows",
                where,
                row,
            )
    if bad_args:
        return RunError(
            f"{what} got nan in its argument '{bad_args[0]}'",
            "the inputs are finite there: check the argument's expression for a log or sqrt of a negative number or a 0/0",
            where,
            row,
        )
    hint = "check its body for a 0/0, inf - inf, 0 * inf, or a log or sqrt of a negative number that this state reaches, and its parameters"
    return RunError(f"{what} gave nan", hint, where, row)


def _finite(obs) -> bool:
    """Whether every number of the observation is finite (False where it is not known)."""
    return obs is not None and bool(np.isfinite(np.asarray(obs, dtype=np.float64)).all())


class TreePolicy:
    """A discrete tree acting in its task's environment: ``reset()`` at each episode's
    start, ``act(obs)`` each step.  A ``strict`` policy (btc eval's) raises
    :class:`~.task.RunError` where a condition it ticks or the action it takes is NaN, and
    numpy's warnings are silenced in its ticks (an inf compares and clips as it is)."""

    def __init__(self, task, root, strict: bool = False):
        self.task = task
        self.root = root
        self.strict = strict
        sites = [leaf for leaf in leaves(root) if isinstance(leaf, Leaf)]
        self.site_of = {id(leaf): i for i, leaf in enumerate(sites)}
        self.history = HistoryFeatures([(leaf.node, leaf.args) for leaf in sites])
        self.last_status: Status | None = None

    def reset(self):
        self.history.reset()

    def value(self, obs) -> np.ndarray:
        """The tick's policy value: logits (discrete) or the unclipped action vector."""
        if self.strict:
            with np.errstate(all="ignore"):
                t = self._tick(obs)
            if t.action is not None and np.isnan(t.action).any():
                assert t.actor is not None  # set with the action
                raise nan_error(t.actor, t.arg_cache[id(t.actor)], t.inputs, t.obs)
        else:
            t = self._tick(obs)
        if t.action is None:
            return self.task.action.default_value()
        return t.action

    def _tick(self, obs) -> Tick:
        inputs = self.task.input_values(obs)
        t = Tick(inputs, self.history.step(inputs), self.site_of, self.strict, obs)
        self.last_status = tick(self.root, t)
        return t

    def act(self, obs):
        action = self.task.action.to_env(self.value(obs))
        return int(action) if self.task.action.discrete else action


# ---- many episodes at once ------------------------------------------------------------
#
# The same semantics over a batch of ticks, one row per episode: a control node ticks a
# child for the rows that reach it, so each row runs exactly the leaves, in the order, the
# one-row interpreter runs for it.  Every expression is elementwise, reduces a last axis
# (numpy does it row by row with the arithmetic it uses for one row) or is a matrix product
# with a batch of operands (numpy's matmul loops over the batch, one row's product at a
# time), so each row's values are the one-row interpreter's bit for bit (a property test
# holds it to that).  A skill's network multiplies the whole batch in one BLAS call, whose
# blocking may differ from one row's: trees that call skills tick one row at a time
# (:func:`batchable`).

SUCCESS, FAILURE = 0, 1


class BatchTick:
    """One tick of a batch: inputs [B, …], history features, each row's action so far,
    and (when counting) how many rows each node ran for."""

    def __init__(
        self,
        inputs: dict,
        history: dict,
        site_of: dict,
        batch: int,
        default: np.ndarray,
        counts: dict | None,
        params: dict | None = None,
        strict: bool = False,
        obs=None,
    ):
        self.inputs, self.history, self.site_of, self.batch = inputs, history, site_of, batch
        self.obs = obs  # [B, …]: the observations the inputs were computed from (for a NaN's message)
        self.strict = strict  # a NaN that a row's tick reads raises (see BatchPolicy)
        self.action = np.repeat(np.asarray(default, dtype=np.float64)[None], batch, 0)
        self.acted = np.zeros(batch, dtype=bool)
        self.counts = counts
        self.params = params  # id(leaf) -> {name: [B, …]}: each row's own parameters (a population)
        self.values: dict = {}

    def leaf_value(self, leaf: Leaf) -> np.ndarray:
        """The leaf's output for every row of the batch, [B, …], computed once a tick."""
        from .expr import evaluate

        key = id(leaf)
        value = self.values.get(key)
        if value is None:
            args = {name: evaluate(e, self.inputs) for name, e in leaf.args.items()}
            site = self.site_of.get(key)
            history = {slot: v for (s, slot), v in self.history.items() if s == site}
            params = leaf.params if self.params is None else self.params[key]
            raw = np.asarray(leaf.node.evaluate(args, params, history), dtype=np.float64)
            shape = leaf.node.body.shape
            value = np.broadcast_to(raw, (self.batch, *shape)) if raw.ndim == len(shape) else raw
            self.values[key] = value
        return value

    def nan_error(self, leaf: Leaf, row: int) -> RunError:
        """The leaf gave NaN in batch row ``row``: its arguments, the inputs and the
        observation there (an argument computed again; a constant one has no batch axis)."""
        from .expr import evaluate

        shapes = dict(leaf.node.args)
        args = {}
        for name, e in leaf.args.items():
            value = np.asarray(evaluate(e, self.inputs))
            args[name] = value[row] if value.ndim > len(shapes[name]) else value
        inputs = {name: np.asarray(v)[row] for name, v in self.inputs.items()}
        obs = None if self.obs is None else np.asarray(self.obs)[row]
        return nan_error(leaf, args, inputs, obs, int(row))


def tick_batch(node, t: BatchTick, rows: np.ndarray) -> np.ndarray:
    """Tick ``node`` for the batch rows ``rows``; their statuses (SUCCESS / FAILURE)."""
    if t.counts is not None:
        t.counts[id(node)] = t.counts.get(id(node), 0) + len(rows)
    if isinstance(node, (Sequence, Fallback)):
        go_on = SUCCESS if isinstance(node, Sequence) else FAILURE
        status = np.full(len(rows), go_on, dtype=np.int8)
        active = np.arange(len(rows))
        for child in node.children:
            if not len(active):
                break
            s = tick_batch(child, t, rows[active])
            status[active] = s
            active = active[s == go_on]
        return status
    value = t.leaf_value(node)[rows]
    if node.kind == "condition":
        if t.strict and np.isnan(value).any():
            raise t.nan_error(node, rows[np.isnan(value)][0])
        return np.where(value >= 0, SUCCESS, FAILURE).astype(np.int8)
    first = ~t.acted[rows]
    chosen = value[first]
    if t.strict and np.isnan(chosen).any():
        raise t.nan_error(node, rows[first][np.isnan(chosen).reshape(len(chosen), -1).any(-1)][0])
    t.action[rows[first]] = chosen
    t.acted[rows] = True
    return np.full(len(rows), SUCCESS, dtype=np.int8)


def batchable(task, root) -> bool:
    """Whether :func:`tick_batch` ticks this tree exactly as :func:`tick` does: only
    Sequence, Fallback and leaves, and no skill in the task's inputs or in any leaf."""
    from .expr import Skill, children

    def plain(e) -> bool:
        return not isinstance(e, Skill) and all(plain(c) for c in children(e))

    exprs = [i.expr for i in task.inputs]
    for leaf in leaves(root):
        if not isinstance(leaf, Leaf):
            return False
        exprs += [leaf.node.body, *leaf.args.values()]
    return all(plain(e) for e in exprs)


class BatchPolicy:
    """A discrete tree ticked for ``batch`` episodes at once: ``reset(rows)`` where
    episodes start, ``act(obs, rows)`` each step with every row's latest observation
    [B, …] and the rows whose episodes are running; ``counts`` (when ``count``) as
    :class:`~btc.runtime.train.prune.CountingPolicy` keeps them.  With ``population``
    each row may run another tree of the same shape (``load(row, tree)``: the same
    structure and nodes, its own parameters), as polishing's candidates are.  ``strict``
    as :class:`TreePolicy`'s: a NaN a row's tick reads raises, its ``row`` named."""

    def __init__(self, task, root, batch: int, count: bool = False, population: bool = False, strict: bool = False):
        self.task, self.root, self.batch = task, root, batch
        self.strict = strict
        sites = [leaf for leaf in leaves(root) if isinstance(leaf, Leaf)]
        self.sites = sites
        self.site_of = {id(leaf): i for i, leaf in enumerate(sites)}
        self.history = HistoryFeatures([(leaf.node, leaf.args) for leaf in sites])
        self.counts: dict | None = {} if count else None
        self.ticks = 0
        self.params: dict | None = None
        if population:
            self.params = {
                id(leaf): {name: np.repeat(np.asarray(v, dtype=np.float64)[None], batch, 0) for name, v in leaf.params.items()}
                for leaf in sites
            }

    def load(self, row: int, tree) -> None:
        """Row ``row`` runs ``tree`` (the same shape as the policy's) from now on."""
        assert self.params is not None
        for mine, theirs in zip(self.sites, leaves(tree)):
            for name, v in theirs.params.items():
                self.params[id(mine)][name][row] = v

    def reset(self, rows: np.ndarray) -> None:
        mask = np.zeros(self.batch, dtype=bool)
        mask[rows] = True
        self.history.reset(mask)

    def act(self, obs: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The environment actions of ``rows`` (an array, one per row)."""
        if self.strict:
            with np.errstate(all="ignore"):
                t = self._tick(obs, rows)
        else:
            t = self._tick(obs, rows)
        self.ticks += len(rows)
        return self.task.action.to_env(t.action[rows])

    def _tick(self, obs: np.ndarray, rows: np.ndarray) -> BatchTick:
        inputs = self.task.input_values(obs)
        default = self.task.action.default_value()
        t = BatchTick(inputs, self.history.step(inputs), self.site_of, self.batch, default, self.counts, self.params, self.strict, obs)
        tick_batch(self.root, t, rows)
        return t
