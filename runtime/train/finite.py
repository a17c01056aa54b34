"""Non-finite values in training: a NaN or ±inf in an observation, a reward, an input, a
node's output, the loss or a gradient ends the stage, with a message that names the
step and, where one is to blame, the node.

The checks are cheap and run always: the policy's output every step (one ``isfinite``),
the loss every minibatch, the gradient norms that clipping computes anyway.  Only when
one fails is the culprit looked for — the inputs, then each node call's output, then the
parameters' gradients — so a run that stays finite pays for three small reductions a
step.  The exception is raised before any optimizer step, so the parameters stay finite
and the stage's best tree so far is still a tree.
"""

from __future__ import annotations

import numpy as np
import torch


class NonFinite(Exception):
    """``what`` went non-finite at environment step ``step`` of ``stage``; ``node`` is the
    node instance to blame (its ``where`` is the definition's span), if one is."""

    def __init__(self, what: str, step: int, node=None, stage: str = "training"):
        super().__init__(what)
        self.what, self.step, self.node, self.stage = what, step, node, stage

    def message(self) -> str:
        return f"{self.stage} stopped at environment step {self.step:,}: {self.what}"

    def __str__(self) -> str:
        return self.message()


def kinds(values) -> str:
    """Which non-finite values an array holds: "nan", "inf", "nan and inf"."""
    a = np.asarray(values, dtype=np.float64)
    found = [name for name, test in (("nan", np.isnan), ("inf", np.isinf)) if test(a).any()]
    return " and ".join(found) or "a non-finite value"


def finite(values) -> bool:
    return bool(np.isfinite(np.asarray(values, dtype=np.float64)).all())


def culprit(model, inputs: dict, history: dict) -> tuple[str, object]:
    """What made the soft model's output non-finite: an input, a node's parameters or a
    node call's output (first in evaluation order), as (description, node or None)."""
    for name, value in inputs.items():
        if not torch.isfinite(value).all():
            return f"input '{name}' is {kinds(value.detach())}", None
    for g, sites in enumerate(model.site_groups):
        node = sites[0].node
        for name, p in model.theta_group(g).items():
            if not torch.isfinite(p).all():
                return f"parameter '{name}' of {describe(node)} is {kinds(p.detach())}", node
    batch = next(iter(inputs.values())).shape[0]
    for g, sites in enumerate(model.site_groups):
        with torch.no_grad():
            out = model._site_outcomes(g, sites, inputs, history, batch)
        if not torch.isfinite(out).all():
            return f"{describe(sites[0].node)} gave {kinds(out)} on these states", sites[0].node
    return "the policy's output is not finite, though every node's is", None


def gradient_culprit(model) -> tuple[str, object]:
    """The node whose parameters got a non-finite gradient (the first), or the critic."""
    for g, sites in enumerate(model.site_groups):
        for name, p in model.theta_group(g).items():
            if p.grad is not None and not torch.isfinite(p.grad).all():
                return f"the gradient of parameter '{name}' of {describe(sites[0].node)} is {kinds(p.grad)}", sites[0].node
    return "a gradient is not finite (of the architecture weights, the log-std or the critic)", None


def describe(node) -> str:
    return f"{node.kind} '{node.name}'"
