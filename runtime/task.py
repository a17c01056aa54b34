"""The task IR: which environment, which inputs the nodes read, and the action type."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .expr import NUMPY, Expr, evaluate
from .nodes import NodeInstance


@dataclass(eq=False)
class Input:
    name: str
    expr: Expr  # over ``obs``
    components: tuple = ()  # names of the components, from ``as [...]``

    @property
    def width(self) -> int:
        return int(np.prod(self.expr.shape)) if self.expr.shape else 1


class RunError(Exception):
    """A mistake that shows only as episodes run (a node's NaN, an info key a step did not
    return, an observation of another shape than its space's): ``what`` happened, a
    ``hint`` of what to do, and ``where``, the place in the source to blame (a compiler
    Span; None: the environment's).  The loop that ran the episode adds which one it was
    (:meth:`during`); btc's API raises it as a CompileError at ``where``."""

    def __init__(self, what: str, hint: str = "", where: Any = None, row: int | None = None):
        super().__init__(what)
        self.what, self.hint, self.where = what, hint, where
        self.row = row  # the batch row it happened in (runtime/batch.py names its episode)
        self.when = ""

    def during(self, seed: int, step: int | None = None) -> RunError:
        """This error, said to have happened in the episode from ``reset(seed=seed)`` (at
        its ``step``-th step, counted from 1)."""
        if not self.when:
            episode = f"the episode from reset(seed = {seed})"
            self.when = f" in {episode}" if step is None else f" at step {step:,} of {episode}"
        return self

    @property
    def message(self) -> str:
        return self.what + self.when + (f"; {self.hint}" if self.hint else "")

    def __str__(self) -> str:
        return self.message


def info_array(value: Any) -> np.ndarray | str:
    """A step's info value as the floats btc reads (a number, a vector or a matrix), or
    what it holds where it is none of these, for an error to say."""
    if isinstance(value, str):
        return f"text ({value if len(value) <= 20 else value[:20] + '…'!r})"
    if value is None or isinstance(value, dict):
        return "None" if value is None else "a dictionary"
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return f"a {type(value).__name__} that is not an array of numbers"
    return array if array.ndim <= 2 else f"a {array.ndim}-D array (shape {array.shape})"


@dataclass(frozen=True)
class ObsField:
    """One part of an observation that is not a Box, as the task reads it: a key of a
    dictionary (``key`` a str), an entry of a tuple (an int) or a whole Discrete
    observation (None); a Box part (its shape and dtype) or a Discrete one (shape ``()``,
    dtype ``"discrete"``, its integer).  The runtime sees such an observation as one float
    vector: the parts' elements, row-major, in the space's order (a dictionary's keys of
    other kinds, such as text, are left out)."""

    key: str | int | None
    shape: tuple
    dtype: str  # numpy dtype name of a Box ("uint8", "float32", …) or "discrete"

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


def flatten_obs(fields: tuple, obs) -> np.ndarray:
    """A dictionary, tuple or Discrete observation (one, not a batch) as the runtime's flat
    vector."""
    return np.concatenate([np.asarray(obs if f.key is None else obs[f.key], dtype=np.float64).reshape(-1) for f in fields])


def keyed(fields: tuple) -> bool:
    """Is the observation a dictionary (``obs["key"]``), rather than a vector (a Box, or the
    flat vector of a Discrete or a tuple observation)?"""
    return any(isinstance(f.key, str) for f in fields)


@dataclass(eq=False)
class ActionSpace:
    """A discrete space (``n`` actions; the policy's value is one logit per action) or a
    continuous box (``n`` = dimension; the value is the action, clipped to the bounds)."""

    discrete: bool
    n: int
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    names: tuple = ()
    default: int = 0  # discrete only: the action of a tick that runs no action node
    # discrete only: the environment's action for each of the task's (``actions =
    # subset(left = 0, …)``); empty: the task's actions are the environment's
    env_actions: tuple = ()

    def env_action(self, index: int) -> int:
        """The environment's action for the task's action ``index``."""
        return int(self.env_actions[index]) if self.env_actions else int(index)

    @property
    def shape(self) -> tuple:
        return (self.n,)

    def default_value(self) -> np.ndarray:
        """The policy value of a tick in which no action node runs."""
        if self.discrete:
            return default_logits(self.n, self.default)
        return np.clip(np.zeros(self.n), self.low, self.high)

    def to_env(self, value):
        """Turn a policy value (logits or action vector) into an environment action."""
        value = np.asarray(value)
        if self.discrete:
            return np.argmax(value, axis=-1)
        return np.clip(value, self.low, self.high).astype(np.float32)

    def name_of(self, index: int) -> str:
        return self.names[index] if self.names else str(index)


def default_logits(n: int, default: int) -> np.ndarray:
    """Logits whose argmax is ``default``: the soft semantics mixes these in where no
    action runs, so its output's argmax agrees with the hard tree's default action."""
    out = np.zeros(n)
    out[default] = 1.0
    return out


@dataclass(frozen=True)
class SuccessRule:
    """When an episode counts as a success: it terminated (reached the goal, not cut off
    by the time limit), or its return reached a threshold (``strict``: passed it)."""

    kind: str  # "terminated" | "return"
    threshold: float = 0.0
    strict: bool = False

    def __call__(self, episode_return: float, terminated: bool) -> bool:
        if self.kind == "terminated":
            return bool(terminated)
        return episode_return > self.threshold if self.strict else episode_return >= self.threshold


@dataclass(eq=False)
class Report:
    """``report NAME = EXPR``: an episode metric, a real evaluated once at the episode's
    end on its last observation (``obs`` and the inputs), the info of its last step
    (``info.KEY`` references) and ``episode_return`` / ``episode_length``."""

    name: str
    expr: Expr
    info_keys: tuple = ()  # ((key, shape), …) of the step's info that the expression reads
    where: Any = None  # the report's place in the source (a compiler Span), for errors

    def value(self, obs, info: dict, episode_return: float, episode_length: int) -> float:
        values: dict = {
            "obs": np.asarray(obs, dtype=np.float64),
            "episode_return": np.asarray(float(episode_return)),
            "episode_length": np.asarray(float(episode_length)),
        }
        hint = "a report reads the info of its episode's last step: read a key the environment returns at every step"
        for key, shape in self.info_keys:
            if key not in info:
                raise RunError(
                    f"report '{self.name}' reads info[\"{key}\"], which the last step (step {episode_length:,}) did not return",
                    hint,
                    self.where,
                )
            value = info_array(info[key])
            if isinstance(value, str):
                raise RunError(
                    f"report '{self.name}' reads info[\"{key}\"], which is {value} at the last step (step {episode_length:,})",
                    "btc reads info values that are numbers, vectors or matrices: read a key that holds one at every step",
                    self.where,
                )
            if value.shape != tuple(shape):
                raise RunError(
                    f"report '{self.name}' reads info[\"{key}\"] of shape {tuple(shape)}, but the last step (step {episode_length:,}) "
                    f"returned one of shape {value.shape}",
                    hint,
                    self.where,
                )
            values["info." + key] = value
        with np.errstate(all="ignore"):  # a 0/0 is the report's NaN, not a numpy warning
            return float(evaluate(self.expr, values))


@dataclass(eq=False)
class Task:
    name: str
    env_id: str
    env_kwargs: dict
    obs_shape: tuple
    inputs: list
    action: ActionSpace
    success: SuccessRule | None = None
    adapter: str = "gym"
    settings: dict = field(default_factory=dict)
    # the standard library's constant() for this action space: extraction's catch-all
    constant: NodeInstance | None = None
    # the parts of a dictionary, tuple or Discrete observation; empty for a Box (obs_shape is then its shape)
    obs_fields: tuple = ()
    # ``report NAME = EXPR`` lines: episode metrics btc eval shows besides the return
    reports: tuple = ()
    # the most steps an episode takes, as the environment declares it (gymnasium's
    # max_episode_steps, or MiniGrid's own max_steps); None: it declares none
    step_limit: int | None = None

    def input(self, name: str) -> Input:
        return next(i for i in self.inputs if i.name == name)

    def make_env(self, env_id: str | None = None, **kwargs):
        from .envs import make_env

        return make_env(
            self.adapter,
            env_id or self.env_id,
            {**self.env_kwargs, **kwargs},
            obs_fields=self.obs_fields,
            env_actions=self.action.env_actions,
        )

    def input_values(self, obs, xp=NUMPY) -> dict:
        """Every input's value for an observation (or a batch of them)."""
        obs = xp.asarray(obs)
        return {i.name: evaluate(i.expr, {"obs": obs}, xp) for i in self.inputs}
