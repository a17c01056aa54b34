"""Execution nodes as the runtime sees them: a node definition instantiated for concrete
argument shapes (the compiler does the instantiating), and how to initialise its
parameters."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .expr import NUMPY, Expr, evaluate


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float


@dataclass(frozen=True)
class Uniform:
    low: float
    high: float


@dataclass(frozen=True, eq=False)
class Value:
    value: np.ndarray


@dataclass(frozen=True, eq=False)
class ParamSpec:
    name: str
    shape: tuple
    init: Normal | Uniform | Value

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        if isinstance(self.init, Value):
            return np.broadcast_to(self.init.value, self.shape).astype(np.float64).copy()
        if isinstance(self.init, Uniform):
            return rng.uniform(self.init.low, self.init.high, size=self.shape)
        return rng.normal(self.init.mean, self.init.std, size=self.shape)


@dataclass(frozen=True, eq=False)
class NodeInstance:
    """A ``condition`` or ``action`` definition with every shape known.

    ``body`` reads the arguments (``Ref`` kind ``arg``), the parameters (kind ``param``)
    and the history features (``History`` by slot).  A condition's body is a real score
    (success where it is ≥ 0); an action's body is a value of the task's action type.
    """

    name: str
    kind: str  # "condition" | "action"
    args: tuple  # ((name, shape), ...)
    params: tuple  # (ParamSpec, ...)
    body: Expr
    histories: tuple  # (History, ...) in slot order
    where: object = None  # the definition's place in the source (a compiler Span), for reports

    @property
    def arg_names(self) -> tuple:
        return tuple(name for name, _ in self.args)

    def param(self, name: str) -> ParamSpec:
        return next(p for p in self.params if p.name == name)

    def n_params(self) -> int:
        return sum(int(np.prod(p.shape)) for p in self.params)

    def evaluate(self, args: dict, params: dict, history: dict, xp=NUMPY):
        return evaluate(self.body, {**args, **params}, xp, history)
