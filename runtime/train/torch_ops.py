"""The expression evaluator's array operations for torch tensors: what the soft semantics
evaluates node bodies and inputs with (:func:`btc.runtime.expr.evaluate` takes an
operations table; the runtime's own is numpy)."""

from __future__ import annotations

import numpy as np
import torch

EINSUM_FROM = 256  # matrix elements (outputs × inputs) from which a batch of matrix–vector products is one einsum


class _Torch:
    """Array operations for torch tensors (imported only when the soft model is used)."""

    @staticmethod
    def asarray(v):
        if isinstance(v, torch.Tensor):
            return v
        return torch.as_tensor(np.asarray(v), dtype=torch.get_default_dtype())

    @staticmethod
    def stack(items, axis):
        return torch.stack(torch.broadcast_tensors(*items), dim=axis)

    matmul = staticmethod(torch.matmul)

    @staticmethod
    def matvec(a, b):
        """Matrices (…, O, I) times vectors (…, I).  torch runs a batch of them as as many
        small products: a `linear(x)` over Humanoid's 348 inputs (17 outputs, 9 sites, 256
        states) took 41 ms a forward pass, against 0.65 ms as one einsum.  Below
        :data:`EINSUM_FROM` elements a matrix keeps matmul, whose rounding every recorded
        figure has."""
        if a.shape[-1] * a.shape[-2] >= EINSUM_FROM:
            return torch.einsum("...oi,...i->...o", a, b)
        return torch.matmul(a, b[..., None])[..., 0]

    sum = staticmethod(lambda v, axis: torch.sum(v, dim=axis))
    atan2 = staticmethod(torch.atan2)
    minimum = staticmethod(torch.minimum)
    maximum = staticmethod(torch.maximum)
    clip = staticmethod(lambda v, lo, hi: torch.minimum(torch.maximum(v, lo), hi))
    exp = staticmethod(torch.exp)
    log = staticmethod(torch.log)
    tanh = staticmethod(torch.tanh)
    sin = staticmethod(torch.sin)
    cos = staticmethod(torch.cos)
    abs = staticmethod(torch.abs)
    sqrt = staticmethod(torch.sqrt)
    sign = staticmethod(torch.sign)
    sigmoid = staticmethod(torch.sigmoid)
    relu = staticmethod(torch.relu)
    softmax = staticmethod(lambda v: torch.softmax(v, dim=-1))


def torch_ops() -> type:
    return _Torch
