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
from .tree import Fallback, Leaf, Sequence, Status, leaves


class Tick:
    """What one tick sees: the inputs, the history features, and the action so far."""

    def __init__(self, inputs: dict, history: dict, site_of: dict):
        self.inputs = inputs
        self.history = history
        self.site_of = site_of  # id(leaf) -> call-site index
        self.action: np.ndarray | None = None
        self.arg_cache: dict = {}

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
            return Status.SUCCESS if float(value) >= 0 else Status.FAILURE
        if t.action is None:
            t.action = np.asarray(value, dtype=np.float64)
        return Status.SUCCESS
    return node.tick(t)  # an extension node type: anything with a tick(Tick) method


class TreePolicy:
    """A discrete tree acting in its task's environment: ``reset()`` at each episode's
    start, ``act(obs)`` each step."""

    def __init__(self, task, root):
        self.task = task
        self.root = root
        sites = [leaf for leaf in leaves(root) if isinstance(leaf, Leaf)]
        self.site_of = {id(leaf): i for i, leaf in enumerate(sites)}
        self.history = HistoryFeatures([(leaf.node, leaf.args) for leaf in sites])
        self.last_status = None

    def reset(self):
        self.history.reset()

    def value(self, obs) -> np.ndarray:
        """The tick's policy value: logits (discrete) or the unclipped action vector."""
        inputs = self.task.input_values(obs)
        t = Tick(inputs, self.history.step(inputs), self.site_of)
        self.last_status = tick(self.root, t)
        if t.action is None:
            return self.task.action.default_value()
        return t.action

    def act(self, obs):
        action = self.task.action.to_env(self.value(obs))
        return int(action) if self.task.action.discrete else action
