"""Making environments for a task: gymnasium ids as they are, and btc's adapters."""

from __future__ import annotations

import importlib
import sys

import gymnasium as gym
import numpy as np

from .task import RunError, flatten_obs

# id prefixes of packages whose environments register when the package is imported
PACKAGES = {"MiniGrid-": "minigrid", "BabyAI-": "minigrid"}

# btc's own environments (runtime/mujoco_envs.py, runtime/ant_envs.py): id -> (entry point, max_episode_steps)
BTC_ENVS = {
    "btc/HalfCheetahHurdle-v0": ("btc.runtime.mujoco_envs:HalfCheetahHurdleEnv", 1000),
    "btc/AntGoal-v0": ("btc.runtime.ant_envs:AntGoalEnv", 500),
    "btc/AntMaze-v0": ("btc.runtime.ant_envs:AntMazeEnv", 1000),
}


def register_btc() -> None:
    """Register btc's own ``btc/…`` ids with gymnasium (their modules load at ``make``)."""
    for env_id, (entry_point, steps) in BTC_ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=entry_point, max_episode_steps=steps)


def register(env_id: str) -> None:
    """Import the package that registers ``env_id`` (MiniGrid's ids need ``import minigrid``;
    btc's own ``btc/…`` ids are registered here).  A MuJoCo environment's deprecation
    warning from gymnasium's own model files is silenced first (:func:`quiet_mujoco`)."""
    register_btc()
    if env_id in gym.registry:
        if "mujoco" in str(gym.registry[env_id].entry_point):
            quiet_mujoco()
        return
    for prefix, module in PACKAGES.items():
        if env_id.startswith(prefix):
            try:
                importlib.import_module(module)
            except ImportError:
                pass


# MuJoCo 4 deprecates the <compiler settotalmass> that gymnasium's half_cheetah.xml (and so
# btc/HalfCheetahHurdle-v0's model) uses; it printed this on stderr at every model compile,
# each environment of a vector env and of every evaluation.
KNOWN_MUJOCO_WARNINGS = ("compiler attribute 'settotalmass' is deprecated",)


def quiet_mujoco() -> None:
    """Install a MuJoCo warning handler that drops :data:`KNOWN_MUJOCO_WARNINGS` and prints
    every other warning as MuJoCo's default handler does ("WARNING: …" on stderr)."""
    import mujoco

    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


def _mujoco_warning(message: str) -> None:
    if not any(known in message for known in KNOWN_MUJOCO_WARNINGS):
        print(f"WARNING: {message}\n", file=sys.stderr, flush=True)


DEFAULT_STEP_LIMIT = 1000  # where an environment declares no step limit, its episodes end here


def declared_step_limit(env) -> int | None:
    """The most steps an episode of ``env`` takes, where the environment says: gymnasium's
    ``max_episode_steps`` (its TimeLimit), or an episode limit of the environment's own
    (MiniGrid's ``max_steps``)."""
    limit = env.spec.max_episode_steps if env.spec is not None else None
    own = getattr(env.unwrapped, "max_steps", None)
    if limit is None and isinstance(own, int):
        limit = own
    return int(limit) if limit else None


def make_env(adapter: str, env_id: str, kwargs: dict, obs_fields: tuple = (), env_actions: tuple = ()):
    """The task's environment as the runtime sees it: a dictionary observation becomes
    one flat float vector (``obs_fields``, runtime/task.py), and with ``env_actions`` the
    action space is the task's subset, action i being the environment's ``env_actions[i]``.
    An environment that declares no step limit (CliffWalking: a tree that walks into the
    cliff's edge for ever) gets gymnasium's TimeLimit at :data:`DEFAULT_STEP_LIMIT`, so
    that every episode of synthesis and of ``btc eval`` ends."""
    if adapter != "gym":
        raise ValueError(f"unknown environment adapter {adapter!r}")
    register(env_id)
    made = gym.make(env_id, **kwargs)
    if declared_step_limit(made) is None:
        made = gym.wrappers.TimeLimit(made, DEFAULT_STEP_LIMIT)
    env: gym.Env = ShapeChecked(made, tuple(obs_fields))
    if obs_fields or env_actions:
        env = Adapted(env, tuple(obs_fields), tuple(env_actions))
    return env


HINT = "fix the environment's observations or its observation_space"


class ShapeChecked(gym.Wrapper):
    """Refuses an observation of another shape than its space says (a Box's, or each Box
    key or entry of a dictionary or tuple): the tree would read the wrong numbers, or a
    vector env would fail to stack it.  One shape comparison a reset or step."""

    def __init__(self, env, obs_fields: tuple):
        super().__init__(env)
        space = env.observation_space
        boxes = [(f.key, f.shape) for f in obs_fields if f.dtype != "discrete"]
        self.shapes = boxes if obs_fields else ([(None, tuple(space.shape))] if isinstance(space, gym.spaces.Box) else [])

    def _check(self, obs, where: str) -> None:
        for key, shape in self.shapes:
            if key is None:
                got, what = np.shape(obs), "an observation of shape"
            else:
                label = f"key {key!r}" if isinstance(key, str) else f"entry {key}"
                try:
                    got, what = np.shape(obs[key]), f"an observation whose {label} has shape"
                except (KeyError, IndexError, TypeError):
                    raise RunError(
                        f"the environment returned an observation without its {label} from {where}, where its observation_space has it",
                        HINT,
                    ) from None
            if got != shape:
                raise RunError(f"the environment returned {what} {got} from {where}, where its observation_space says {shape}", HINT)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._check(obs, "reset()")
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        self._check(out[0], "step()")
        return out


class Adapted(gym.Wrapper):
    """A dictionary, tuple or Discrete observation as the flat vector; the task's action subset."""

    def __init__(self, env, obs_fields: tuple, env_actions: tuple):
        super().__init__(env)
        self.obs_fields, self.env_actions = obs_fields, env_actions
        if obs_fields:
            size = sum(f.size for f in obs_fields)
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float64)
        if env_actions:
            self.action_space = gym.spaces.Discrete(len(env_actions))

    def _obs(self, obs):
        return flatten_obs(self.obs_fields, obs) if self.obs_fields else obs

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._obs(obs), info

    def step(self, action):
        if self.env_actions:
            action = self.env_actions[int(action)]
        elif isinstance(self.env.action_space, gym.spaces.Discrete):
            action = int(np.asarray(action).item())  # toy_text envs index tables with it: a 0-d array is unhashable
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._obs(obs), reward, terminated, truncated, info


def known_ids() -> list:
    register_btc()
    return sorted(gym.registry.keys())


register_btc()
