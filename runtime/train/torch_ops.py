"""The expression evaluator's array operations for torch tensors: what the soft semantics
evaluates node bodies and inputs with (:func:`btc.runtime.expr.evaluate` takes an
operations table; the runtime's own is numpy)."""

from __future__ import annotations

import numpy as np
import torch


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
