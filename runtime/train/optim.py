"""Adam's step and gradient-norm clipping without torch.optim's per-call machinery.

PPO takes two or three optimizer steps per minibatch on a few small tensors, where
``torch.optim.Adam.step`` and ``clip_grad_norm_`` spend most of their time in Python
(hooks, dynamo guards, grouping by device and dtype): about 0.45 ms and 0.2 ms a call
here, more than the arithmetic.  These functions perform the same tensor operations, in
the same order, as torch's ``foreach`` implementations (Adam without weight decay,
amsgrad, maximize or capturable; the 2-norm), so every parameter comes out bit for bit
the same (a test holds them to that); the optimizers stay ``torch.optim.Adam`` objects,
whose state, state dicts and checkpoints are unchanged.
"""

from __future__ import annotations

import torch

_ONE = torch.tensor(1.0)  # the step counters' increment, as torch wraps it for CPU steps


@torch.no_grad()
def adam_step(opt: torch.optim.Adam) -> None:
    """One step of ``opt`` on the parameters that have a gradient."""
    for group in opt.param_groups:
        params = [p for p in group["params"] if p.grad is not None]
        if not params:
            continue
        if group["weight_decay"] or group["amsgrad"] or group["maximize"] or group["capturable"] or group["fused"]:
            raise ValueError("adam_step performs plain Adam only")
        grads = [p.grad for p in params]
        states = [opt.state[p] for p in params]
        for p, state in zip(params, states):
            if not state:  # torch's lazy initialisation, CPU step counters
                state["step"] = torch.tensor(0.0, dtype=torch.float64 if torch.get_default_dtype() == torch.float64 else torch.float32)
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        steps = [s["step"] for s in states]
        exp_avgs = [s["exp_avg"] for s in states]
        exp_avg_sqs = [s["exp_avg_sq"] for s in states]
        beta1, beta2 = group["betas"]
        lr = group["lr"]
        torch._foreach_add_(steps, _ONE, alpha=1.0)
        torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sqs, beta2)
        torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
        counts = [s.item() for s in steps]
        step_size = [(lr / (1 - beta1**t)) * -1 for t in counts]
        correction2_sqrt = [(1 - beta2**t) ** 0.5 for t in counts]
        denom = torch._foreach_sqrt(exp_avg_sqs)
        torch._foreach_div_(denom, correction2_sqrt)
        torch._foreach_add_(denom, group["eps"])
        torch._foreach_addcdiv_(params, exp_avgs, denom, step_size)


def clip_grad_norm(params: list, max_norm: float) -> torch.Tensor:
    """Scale the gradients of ``params`` so that their joint 2-norm is at most
    ``max_norm``; returns the norm before clipping (0 where none has a gradient)."""
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return torch.tensor(0.0)
    with torch.no_grad():
        total = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads, 2.0)), 2.0)
        coef = torch.clamp(float(max_norm) / (total + 1e-6), max=1.0)
        torch._foreach_mul_(grads, coef)
    return total


def zero_grad(params: list) -> None:
    """``optimizer.zero_grad(set_to_none=True)`` for these parameters."""
    for p in params:
        p.grad = None
