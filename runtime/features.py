"""History features: the values of ``integral(e)`` and ``prev(e)`` for every call site,
computed once per tick before the tree (or the derivation graph) is evaluated.

A call site is a node instance with its argument expressions.  Because the compiler
rejects a history operand that reads a parameter, every feature depends only on the
inputs, so the features can be computed here, stored with a rollout and fed to the
differentiable model as plain data.  ``integral`` includes the current tick; ``prev``
is the previous tick's value, and at an episode's first tick the current one.
"""

from __future__ import annotations

import numpy as np

from .expr import NUMPY, evaluate, substitute


class HistoryFeatures:
    def __init__(self, sites):
        """``sites`` is a list of (NodeInstance, args) pairs; args map argument names to
        expressions over the task's inputs."""
        self.features = []  # (site index, slot, op, operand over inputs)
        for i, (node, args) in enumerate(sites):
            for h in node.histories:
                self.features.append((i, h.slot, h.op, substitute(h.operand, args)))
        self.state = [None] * len(self.features)

    def __len__(self):
        return len(self.features)

    def reset(self, mask=None):
        """Forget the history: all of it, or (for a batch) the rows where ``mask`` holds."""
        if mask is None:
            self.state = [None] * len(self.features)
            return
        mask = np.asarray(mask, dtype=bool)
        for k, value in enumerate(self.state):
            if value is not None:
                value = value.copy()
                value[mask] = np.nan  # marks "no history": filled on the next step
                self.state[k] = value

    def step(self, inputs: dict) -> dict:
        """Advance one tick; returns {(site, slot): value}."""
        out = {}
        for k, (site, slot, op, operand) in enumerate(self.features):
            value = np.asarray(evaluate(operand, inputs, NUMPY), dtype=np.float64)
            last = self.state[k]
            if op == "integral":
                if last is None:
                    new = value.copy()
                else:
                    new = np.where(np.isnan(last), value, last + value)
                self.state[k] = new
                out[site, slot] = new
            else:  # prev
                if last is None:
                    prev = value.copy()
                else:
                    prev = np.where(np.isnan(last), value, last)
                self.state[k] = value.copy()
                out[site, slot] = prev
        return out

    def for_site(self, values: dict, site: int) -> dict:
        return {slot: v for (s, slot), v in values.items() if s == site}
