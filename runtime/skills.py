"""Skills: pre-trained primitive policies that expressions call, ``forward(x)``.

A skill is declared in a .bt file (``skill NAME { … }``, docs/language.md "Skills"): its
environment, what its policy observes (one input over ``obs``), the reward it is trained
for (an expression over ``obs``, ``act``, ``next_obs``, the environment's ``reward`` and
its ``info``) and its policy's shape, an MLP.  ``btc skills FILE`` trains it
(``runtime/train/skill_ppo.py``) and writes ``NAME.pt``, the policy's state dict, and
``NAME.json``, its manifest, into the skill's directory; the compiler looks them up there
where an expression calls the skill, and refuses weights trained for another declaration.

This module is numpy only: the declaration, the frozen policy as the expression
evaluator runs it (numpy in the tick interpreter, torch in the soft semantics, through
the same operations table), the environment with the declared reward, and the
manifest's checks.  Loading and saving the ``.pt`` files needs torch
(``runtime/train/skill_weights.py``).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from .envs import register
from .expr import NUMPY, Expr, evaluate
from .task import info_array

FORMAT = "btc-skill/1"  # the manifest's format; a reader refuses any other
OBS_EPS = 1e-8  # the observation normaliser: (x - mean) / sqrt(var + OBS_EPS), clipped to ±OBS_CLIP
OBS_CLIP = 10.0


class SkillError(Exception):
    """A skill's weights or environment do not fit its declaration (the compiler reports
    it at the skill's place in the source)."""


@dataclass(eq=False)
class SkillSpec:
    """A checked ``skill`` block: everything training needs and everything its weights
    must fit."""

    name: str
    env_id: str
    env_kwargs: dict
    obs_shape: tuple
    input_name: str
    input_expr: Expr  # over ``obs``: what the policy reads
    input_text: str  # as written
    low: np.ndarray  # the action space's bounds
    high: np.ndarray
    reward: Expr  # over obs, act, next_obs, reward and "info.KEY" references
    reward_text: str
    info_keys: tuple  # ((key, shape), …) the reward reads from the step's info
    hidden: tuple  # the MLP's hidden widths
    steps: int  # training budget, environment steps
    seed: int
    directory: str  # where NAME.pt and NAME.json live
    where: Any = None  # the block's name in the source (a compiler Span), for reports

    @property
    def in_shape(self) -> tuple:
        return tuple(self.input_expr.shape)

    @property
    def in_size(self) -> int:
        return int(np.prod(self.in_shape)) if self.in_shape else 1

    @property
    def n_act(self) -> int:
        return int(self.low.shape[0])

    @property
    def weights_path(self) -> str:
        return os.path.join(self.directory, f"{self.name}.pt")

    @property
    def manifest_path(self) -> str:
        return os.path.join(self.directory, f"{self.name}.json")

    def layer_shapes(self) -> dict:
        """The state dict's tensors and their shapes: the observation normaliser, the
        MLP's linear layers (PyTorch's ``[out, in]`` weights), the Gaussian's log-std."""
        widths = (self.in_size, *self.hidden, self.n_act)
        shapes: dict = {"obs_mean": [self.in_size], "obs_var": [self.in_size]}
        for i, (a, b) in enumerate(zip(widths, widths[1:])):
            shapes[f"layers.{i}.weight"] = [b, a]
            shapes[f"layers.{i}.bias"] = [b]
        shapes["log_std"] = [self.n_act]
        return shapes

    def declaration(self) -> dict:
        """What the weights were trained for, as the manifest records it; weights whose
        manifest says otherwise are refused."""
        return {
            "env": {"id": self.env_id, "kwargs": self.env_kwargs},
            "observation": {
                "shape": list(self.obs_shape),
                "input": self.input_name,
                "expr": self.input_text,
                "shape_read": list(self.in_shape),
            },
            "action": {"low": self.low.tolist(), "high": self.high.tolist()},
            "reward": self.reward_text,
            "policy": {"kind": "mlp", "hidden": list(self.hidden), "activation": "tanh"},
            "steps": self.steps,
            "seed": self.seed,
        }

    def declaration_sha256(self) -> str:
        return hashlib.sha256(json.dumps(self.declaration(), sort_keys=True).encode()).hexdigest()

    def observe(self, obs) -> np.ndarray:
        """What the policy reads of an observation (or a batch of them)."""
        return np.asarray(evaluate(self.input_expr, {"obs": np.asarray(obs, dtype=np.float64)}), dtype=np.float64)

    def make_env(self) -> gym.Env:
        """The skill's environment, rewarding the declared reward."""
        register(self.env_id)
        return DeclaredReward(gym.make(self.env_id, **self.env_kwargs), self)


@dataclass(eq=False)
class SkillNet:
    """A trained skill's frozen policy: normalise the input, the MLP (tanh between its
    layers), the Gaussian's mean clipped to the action space: the action the skill takes.
    :meth:`apply` runs it with any operations table, so the tick interpreter (numpy) and
    the soft semantics (torch; the weights are constants there, never parameters) compute
    one function."""

    in_shape: tuple
    obs_mean: np.ndarray
    obs_var: np.ndarray
    layers: tuple  # ((W [out, in], b [out]), …)
    low: np.ndarray
    high: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    @staticmethod
    def from_state(spec: SkillSpec, state: dict) -> SkillNet:
        """The policy from its state dict ({name: float array}), whose tensors must have
        ``spec.layer_shapes()``."""
        want = spec.layer_shapes()
        if set(state) != set(want):
            raise SkillError(f"its tensors are {sorted(state)}, not {sorted(want)}")
        for key, shape in want.items():
            if list(state[key].shape) != shape:
                raise SkillError(f"its tensor '{key}' has shape {list(state[key].shape)}, not {shape}")
            if not np.all(np.isfinite(state[key])):
                raise SkillError(f"its tensor '{key}' holds a NaN or an infinity")
        n = len(spec.hidden) + 1
        layers = tuple((state[f"layers.{i}.weight"], state[f"layers.{i}.bias"]) for i in range(n))
        return SkillNet(spec.in_shape, state["obs_mean"], state["obs_var"], layers, spec.low, spec.high)

    def std(self) -> np.ndarray:
        """The normaliser's divisor, sqrt(obs_var + OBS_EPS): the exports print these very
        numbers, so they divide by what the interpreter divides by."""
        return np.sqrt(np.asarray(self.obs_var, dtype=np.float64) + OBS_EPS)

    def _arrays(self, xp) -> tuple:
        """The weights converted once per operations table: (mean, std, [(Wᵀ, b)], low, high)."""
        arrays = self._cache.get(xp)
        if arrays is None:
            std = self.std()
            layers = [(xp.asarray(np.asarray(w, dtype=np.float64).T.copy()), xp.asarray(b)) for w, b in self.layers]
            arrays = (xp.asarray(self.obs_mean), xp.asarray(std), layers, xp.asarray(self.low), xp.asarray(self.high))
            self._cache[xp] = arrays
        return arrays

    def apply(self, x, xp=NUMPY):
        """The skill's action for inputs ``x`` ([..., in_shape]): [..., n_act]."""
        mean, std, layers, low, high = self._arrays(xp)
        if self.in_shape == ():
            x = x[..., None]
        h = xp.clip((x - mean) / std, xp.asarray(-OBS_CLIP), xp.asarray(OBS_CLIP))
        for i, (w, b) in enumerate(layers):
            h = xp.matmul(h, w) + b
            if i < len(layers) - 1:
                h = xp.tanh(h)
        return xp.clip(h, low, high)


class DeclaredReward(gym.Wrapper):
    """A skill's environment whose reward is the declared expression.  The action is
    clipped to the bounds before it is applied, and the expression reads that action;
    the environment's own reward stays in ``info["env_reward"]``."""

    def __init__(self, env: gym.Env, spec: SkillSpec):
        super().__init__(env)
        self.skill = spec
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs) -> tuple:
        obs, info = self.env.reset(**kwargs)
        self._obs = np.asarray(obs, dtype=np.float64)
        return obs, info

    def step(self, action) -> tuple:
        spec = self.skill
        act = np.clip(np.asarray(action, dtype=np.float64).reshape(spec.n_act), spec.low, spec.high)
        obs, reward, terminated, truncated, info = self.env.step(act.astype(self.env.action_space.dtype))
        values: dict = {"obs": self._obs, "next_obs": np.asarray(obs, dtype=np.float64), "act": act, "reward": np.asarray(float(reward))}
        for key, shape in spec.info_keys:
            if key not in info:
                raise SkillError(f"{spec.env_id}'s step returned no info['{key}'], which the reward of skill '{spec.name}' reads")
            value = info_array(info[key])
            if isinstance(value, str):
                raise SkillError(f"{spec.env_id}'s info['{key}'] is {value} in this step, which the reward of skill '{spec.name}' reads")
            if value.shape != tuple(shape):
                raise SkillError(f"{spec.env_id}'s info['{key}'] has shape {value.shape} in this step, {tuple(shape)} in the first")
            values["info." + key] = value
        declared = float(evaluate(spec.reward, values))
        self._obs = values["next_obs"]
        return obs, declared, terminated, truncated, {**info, "env_reward": float(reward)}


def numeric_info(info: dict) -> dict:
    """The keys of a step's info that a reward may read: numbers and numeric arrays of
    rank ≤ 2 (with their shapes)."""
    read = {key: info_array(value) for key, value in info.items() if isinstance(key, str)}
    return {key: tuple(a.shape) for key, a in read.items() if not isinstance(a, str)}


def unreadable_info(info: dict) -> dict:
    """The keys of a step's info that :func:`numeric_info` leaves out, each with what it
    holds (text, a dictionary): an error names it, not "no key"."""
    read = {key: info_array(value) for key, value in info.items() if isinstance(key, str)}
    return {key: a for key, a in read.items() if isinstance(a, str)}


def read_manifest(spec: SkillSpec) -> dict:
    """The skill's manifest, checked against its declaration and its weights file (the
    file's sha256); raises :class:`SkillError` with what does not fit."""
    path = spec.manifest_path
    if not os.path.exists(path):
        if not os.path.exists(spec.weights_path):
            raise SkillError(f"no trained weights: {spec.weights_path} and its manifest {path} do not exist")
        raise SkillError(f"{path}, the manifest of {spec.weights_path}, does not exist")
    try:
        with open(path, encoding="utf-8") as f:
            manifest = json.load(f)
    except (OSError, ValueError) as e:
        raise SkillError(f"cannot read {path}: {e}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise SkillError(f"{path} is not a btc skill manifest (format {FORMAT})")
    check_fields(manifest, path)
    trained = manifest["declaration"]
    now = spec.declaration()
    changed = [key for key in now if trained.get(key) != now[key]]
    if changed:
        listed = ", ".join(changed)
        raise SkillError(f"{path} was trained for another declaration (its {listed} differ{'s' if len(changed) == 1 else ''})")
    if not os.path.exists(spec.weights_path):
        raise SkillError(f"{spec.weights_path} does not exist (its manifest {path} does)")
    if file_sha256(spec.weights_path) != manifest["weights"]["sha256"]:
        raise SkillError(f"{spec.weights_path} is not the file its manifest {path} describes (another sha256)")
    return manifest


_NUMBER = (int, float)
# What btc reads of a manifest (the compiler, btc check, btc skills), as JSON types: a field
# of another type is refused by name, not met as a TypeError wherever it is read.
FIELDS: dict = {
    "declaration": (dict, "an object"),
    "weights": (dict, "an object"),
    "weights.file": (str, "a string"),
    "weights.sha256": (str, "a string"),
    "training": (dict, "an object"),
    "training.steps": (int, "a whole number"),
    "score": (dict, "an object"),
    **{f"score.{key}": (_NUMBER, "a number") for key in ("mean", "std", "env_mean", "env_std")},
    "score.episodes": (int, "a whole number"),
}


def check_fields(manifest: dict, path: str) -> None:
    """Every field of :data:`FIELDS` is there, of its type (a JSON true is no number)."""
    for name, (kind, what) in FIELDS.items():
        parent, _, key = name.rpartition(".")
        holder = manifest[parent] if parent else manifest
        if key not in holder:
            raise SkillError(f"{path} has no field '{name}'")
        value = holder[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            shown = json.dumps(value)
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            raise SkillError(f"field '{name}' of {path} is {shown}, not {what}")


def file_sha256(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()
