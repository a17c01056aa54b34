"""btc's own MuJoCo environments, registered as ``btc/…`` gymnasium ids (runtime/envs.py).

``btc/HalfCheetahHurdle-v0`` is gymnasium's HalfCheetah-v5 with hurdles in its model, the
task of the paper's Appendix C.3 (after pi-PRL's ``half_cheetah_hurdle.py``): the cheetah
runs forward over ``hurdles`` bars to a target past the last one.  The model is
gymnasium's own ``half_cheetah.xml`` with the hurdles and the target added, generated at
``make`` time and written to a content-named file in the temporary directory (passed as
``xml_file=``), so every keyword combination gets its own model.

* Hurdle ``i`` (0, 1, …) is a box of half-size (0.05, 1, 0.03·height_scale) centred at
  x = 3 + 4·i, z = 0.2 (the paper's hurdles at x = 3, 7, 11; ``height_scale`` stretches
  the bar about its centre, so its top is at 0.2 + 0.03·height_scale: 0.23 m, 0.26 m at
  2×, 0.35 m at 5×, 0.425 m at 7.5×, 0.5 m at 10×).  It collides with the cheetah as the
  floor does.
* The target is a sphere of radius 1 at (last hurdle + 1, 0, 0.5), drawn but not solid
  (12 for the original three hurdles).  Reaching it (the torso's centre within the
  sphere) ends the episode with ``terminated`` and ``info["success"] = 1``; otherwise the
  time limit (1000 steps, as HalfCheetah-v5) truncates it.
* Observation (20 reals): HalfCheetah-v5's 17 (``qpos[1:]``, ``qvel``), then the next
  hurdle's x minus the back foot's x (the hurdles the back foot has not passed; 4.0, the
  spacing, once none is ahead), the torso's x position, and the target's x minus it.
  Every variant has the same observation space, so a tree runs in another one with
  ``btc eval --env``.
* Reward: HalfCheetah-v5's (``forward_reward_weight · x_velocity − ctrl_cost_weight ·
  |a|²``), whose forward term sums to the distance run over ``dt``, plus ``goal_bonus``
  (default 100) in the step that reaches the target.  The return is thus highest for
  reaching the target, and sooner is better only through the control cost.
* ``info``: HalfCheetah-v5's ``x_position``, ``x_velocity``, ``reward_forward``,
  ``reward_ctrl``, and ``z_position`` (the torso's height), ``z_velocity`` (its vertical
  velocity over the step), ``reward_goal``, ``next_hurdle_dx``, ``hurdles_cleared``
  (hurdles behind the back foot), ``distance_to_target`` (from the torso's centre to the
  target's) and ``success`` (0 or 1).
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile

import numpy as np
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
from gymnasium.spaces import Box

HURDLE_FIRST = 3.0  # x of the first hurdle
HURDLE_SPACING = 4.0
HURDLE_HALF_SIZE = (0.05, 1.0, 0.03)
HURDLE_Z = 0.2
TARGET_RADIUS = 1.0
TARGET_Z = 0.5
MAX_HURDLES = 1000


def hurdle_positions(hurdles: int) -> list:
    """The hurdles' x positions: 3, 7, 11, …"""
    return [HURDLE_FIRST + HURDLE_SPACING * i for i in range(hurdles)]


def target_x(hurdles: int) -> float:
    """The target's x: one past the last hurdle (12 for three), 1 with none."""
    return (hurdle_positions(hurdles)[-1] if hurdles else 0.0) + 1.0


def hurdle_xml(hurdles: int = 3, height_scale: float = 1.0) -> str:
    """The model: gymnasium's half_cheetah.xml with the hurdles, the target and a floor
    long enough for them."""
    import gymnasium

    template = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "half_cheetah.xml")
    with open(template, encoding="utf-8") as f:
        text = f.read()
    hx, hy, hz = HURDLE_HALF_SIZE
    goal = target_x(hurdles)
    added = [
        f'    <geom name="hurdle{i}" type="box" pos="{x:g} 0 {HURDLE_Z:g}" size="{hx:g} {hy:g} {hz * height_scale:g}" '
        'contype="0" conaffinity="1" condim="3" rgba="0.9 0.2 0.2 1"/>'
        for i, x in enumerate(hurdle_positions(hurdles))
    ]
    added.append(f'    <site name="target" type="sphere" pos="{goal:g} 0 {TARGET_Z:g}" size="{TARGET_RADIUS:g}" rgba="0.2 0.9 0.2 0.25"/>')
    floor = max(40.0, goal + 20.0)
    text, n = re.subn(r'(name="floor" pos="0 0 0" rgba="[^"]*" )size="40 40 40"', rf'\1size="{floor:g} 40 40"', text)
    if n != 1 or text.count("</worldbody>") != 1:
        raise RuntimeError(f"{template} is not the HalfCheetah model btc/HalfCheetahHurdle-v0 was written for")
    return text.replace("</worldbody>", "\n".join(added) + "\n  </worldbody>")


def model_file(hurdles: int = 3, height_scale: float = 1.0) -> str:
    """The hurdle model's file (:func:`content_file`)."""
    return content_file("half_cheetah_hurdle", hurdle_xml(hurdles, height_scale))


def content_file(stem: str, text: str) -> str:
    """A generated model written to the temporary directory under a name of its content's
    hash (written once, atomically, so parallel processes may make it)."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    folder = os.path.join(tempfile.gettempdir(), "btc-mujoco")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{stem}-{digest}.xml")
    if not os.path.exists(path):
        fd, partial = tempfile.mkstemp(dir=folder, suffix=".xml")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(partial, path)
    return path


class HalfCheetahHurdleEnv(HalfCheetahEnv):
    """HalfCheetah-v5 over hurdles to a target (the module's docstring says what it
    observes, rewards and reports)."""

    def __init__(self, hurdles: int = 3, height_scale: float = 1.0, goal_bonus: float = 100.0, **kwargs):
        if isinstance(hurdles, bool) or not isinstance(hurdles, (int, np.integer)) or not 0 <= hurdles <= MAX_HURDLES:
            raise ValueError(f"hurdles must be a whole number from 0 to {MAX_HURDLES}, not {hurdles!r}")
        if isinstance(height_scale, bool) or not isinstance(height_scale, (int, float)) or not 0 < height_scale <= 100:
            raise ValueError(f"height_scale must be a number above 0 and at most 100, not {height_scale!r}")
        if "xml_file" in kwargs or "exclude_current_positions_from_observation" in kwargs:
            raise ValueError("btc/HalfCheetahHurdle-v0 makes its own model and observation")
        self.hurdles = int(hurdles)
        self.height_scale = float(height_scale)
        self.goal_bonus = float(goal_bonus)
        self.hurdle_x = np.asarray(hurdle_positions(self.hurdles), dtype=np.float64)
        self.target = np.array([target_x(self.hurdles), 0.0, TARGET_Z])
        super().__init__(xml_file=model_file(self.hurdles, self.height_scale), **kwargs)
        self.observation_space = Box(low=-np.inf, high=np.inf, shape=(20,), dtype=np.float64)
        self.observation_structure = {**self.observation_structure, "hurdle": 3}
        self._torso = self.model.body("torso").id
        self._bfoot = self.model.body("bfoot").id

    def _next_hurdle_dx(self) -> float:
        foot = float(self.data.xpos[self._bfoot][0])
        ahead = self.hurdle_x[self.hurdle_x >= foot]
        return float(ahead[0] - foot) if ahead.size else HURDLE_SPACING

    def _get_obs(self):
        x = float(self.data.qpos[0])
        extra = np.array([self._next_hurdle_dx(), x, self.target[0] - x])
        return np.concatenate((super()._get_obs(), extra))

    def step(self, action):
        x_before, z_before = float(self.data.qpos[0]), float(self.data.xpos[self._torso][2])
        self.do_simulation(action, self.frame_skip)
        x_after, z_after = float(self.data.qpos[0]), float(self.data.xpos[self._torso][2])
        x_velocity = (x_after - x_before) / self.dt
        distance = float(np.linalg.norm(self.data.xpos[self._torso] - self.target))
        reached = distance < TARGET_RADIUS
        reward, reward_info = self._get_rew(x_velocity, action)
        goal = self.goal_bonus if reached else 0.0
        foot = float(self.data.xpos[self._bfoot][0])
        info = {
            "x_position": x_after,
            "x_velocity": x_velocity,
            "z_position": z_after,
            "z_velocity": (z_after - z_before) / self.dt,
            **reward_info,
            "reward_goal": goal,
            "next_hurdle_dx": self._next_hurdle_dx(),
            "hurdles_cleared": int(np.sum(self.hurdle_x < foot)),
            "distance_to_target": distance,
            "success": int(reached),
        }
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward + goal, reached, False, info

    def _get_reset_info(self):
        return {
            "x_position": float(self.data.qpos[0]),
            "next_hurdle_dx": self._next_hurdle_dx(),
            "hurdles_cleared": 0,
            "distance_to_target": float(np.linalg.norm(self.data.xpos[self._torso] - self.target)),
            "success": 0,
        }
