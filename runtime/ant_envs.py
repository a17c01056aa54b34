"""btc's Ant environments, registered as ``btc/…`` gymnasium ids (runtime/envs.py): the
paper's random-goal and cross-maze tasks (its appendix C.3, after pi-PRL's
``random_goal_ant.py`` and ``cross_maze_ant.py``).

Both are gymnasium's Ant-v5 (its ``ant.xml``, gait, control and healthy termination) with
a goal in the plane, and both observe alike, so a tree runs in either and in every variant
with ``btc eval --env``:

* Observation (31 reals): Ant-v5's with the torso's x, y first and no contact forces
  (``exclude_current_positions_from_observation=False``,
  ``include_cfrc_ext_in_observation=False``: ``qpos`` 15, ``qvel`` 14), then the goal's x, y.
  ``obs[2:29]`` is plain Ant-v5's observation with ``include_cfrc_ext_in_observation =
  false`` (27 reals), what a skill trained on Ant-v5 reads.
* Reward: the progress towards the goal, ``(distance before − distance after) / dt`` (so
  the return is the distance covered over ``dt``), plus ``goal_bonus`` (default 10) in the
  step that reaches it.  Ant-v5's own forward, healthy, control and contact terms are left
  out: the skills carry them.
* The goal is reached when the torso's centre (x, y) is within ``goal_radius`` of it; that
  ends the episode with ``terminated`` and ``info["success"] = 1``, and nothing else
  terminates it: an Ant that turned over stays where it is until the time limit
  (``terminate_when_unhealthy`` defaults to false here, so that ``terminated`` means
  success; passing true ends the episode on Ant-v5's unhealthy z range as well).
* ``info``: Ant-v5's ``x_position``, ``y_position``, ``x_velocity``, ``y_velocity``, and
  ``goal_x``, ``goal_y``, ``distance`` (to the goal, after the step), ``reward_progress``,
  ``reward_goal``, ``success`` (0 or 1).

``btc/AntGoal-v0`` (500 steps): the goal is drawn at reset uniformly in angle and in radius
in ``[goal_min, goal_max]`` (1, 5), reached within 0.25.  ``btc/AntMaze-v0`` (1000 steps):
the cross-shaped maze, walls generated into Ant-v5's model at ``make`` time with every
length multiplied by ``scale`` (Table 7's 0.8×–1.8× mazes); the goal is one of (6, 6),
(6, −6), (12, 0), times ``scale``, drawn at reset, reached within 1.  ``goal = [x, y]``
fixes the goal of either (for evaluation).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.spaces import Box

from .mujoco_envs import content_file

# The cross maze at scale 1: a corridor along x (|y| <= 2, -2 <= x <= 14) crossed by one
# along y (4 <= x <= 8, |y| <= 8); the Ant starts at the origin, at the west arm's middle.
MAZE_HALF_WIDTH = 2.0
MAZE_WEST, MAZE_EAST, MAZE_CROSS_X, MAZE_ARM = -2.0, 14.0, 6.0, 8.0
MAZE_GOALS = ((6.0, 6.0), (6.0, -6.0), (12.0, 0.0))
WALL_HALF_THICKNESS = 0.25
WALL_HALF_HEIGHT = 0.5


def maze_walls(scale: float = 1.0) -> list:
    """The maze's twelve walls as (x, y, half-length along x, half-length along y): the
    four ends of the cross and the eight sides of its arms."""
    w, t = MAZE_HALF_WIDTH * scale, WALL_HALF_THICKNESS
    west, east, cx, arm = MAZE_WEST * scale, MAZE_EAST * scale, MAZE_CROSS_X * scale, MAZE_ARM * scale
    x0, x1 = cx - w, cx + w  # the cross arm's sides
    walls = [
        (west - t, 0.0, t, w + t),  # west end
        (east + t, 0.0, t, w + t),  # east end
        (cx, arm + t, w + t, t),  # north end
        (cx, -arm - t, w + t, t),  # south end
    ]
    for side in (1.0, -1.0):
        walls.append(((west + x0) / 2, side * (w + t), (x0 - west) / 2 + t, t))  # west arm
        walls.append(((x1 + east) / 2, side * (w + t), (east - x1) / 2 + t, t))  # east arm
        walls.append((x0 - t, side * (w + arm) / 2, t, (arm - w) / 2))  # cross arm, west side
        walls.append((x1 + t, side * (w + arm) / 2, t, (arm - w) / 2))  # cross arm, east side
    return walls


def maze_xml(scale: float = 1.0) -> str:
    """The model: gymnasium's ant.xml with the maze's walls and a floor that holds them."""
    import gymnasium

    template = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "ant.xml")
    with open(template, encoding="utf-8") as f:
        text = f.read()
    walls = [
        f'    <geom name="wall{i}" type="box" pos="{x:g} {y:g} {WALL_HALF_HEIGHT:g}" '
        f'size="{hx:g} {hy:g} {WALL_HALF_HEIGHT:g}" contype="1" conaffinity="1" condim="3" rgba="0.5 0.5 0.6 1"/>'
        for i, (x, y, hx, hy) in enumerate(maze_walls(scale))
    ]
    floor = max(40.0, (MAZE_EAST + MAZE_ARM) * scale + 10.0)
    text, n = re.subn(r'(<geom [^>]*name="floor"[^>]*)size="40 40 40"', rf'\1size="{floor:g} {floor:g} 40"', text)
    if n != 1 or text.count("</worldbody>") != 1:
        raise RuntimeError(f"{template} is not the Ant model btc/AntMaze-v0 was written for")
    return text.replace("</worldbody>", "\n".join(walls) + "\n  </worldbody>")


def maze_model_file(scale: float = 1.0) -> str:
    """The maze's model file (runtime/mujoco_envs.py's content_file)."""
    return content_file("ant_maze", maze_xml(scale))


def _number(name: str, value, low: float | None = None, high: float | None = None) -> float:
    """A keyword's number, finite, in ``[low, high]`` where given; else a ValueError."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)
    if not ok or (low is not None and value < low) or (high is not None and value > high):
        bounds = " and ".join(([] if low is None else [f"at least {low:g}"]) + ([] if high is None else [f"at most {high:g}"]))
        raise ValueError(f"{name} must be a finite number{' ' + bounds if bounds else ''}, not {value!r}")
    return float(value)


def _fixed_goal(goal) -> np.ndarray | None:
    if goal is None:
        return None
    if (
        not isinstance(goal, (list, tuple))
        or len(goal) != 2
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in goal)
    ):
        raise ValueError(f"goal must be none or a list [x, y] of two numbers, not {goal!r}")
    return np.asarray(goal, dtype=np.float64)


class _AntToGoal(AntEnv):
    """Ant-v5 walking to a goal in the plane (the module's docstring says what it observes,
    rewards and reports); subclasses draw the goal."""

    env_name = ""

    def __init__(self, goal_radius: float, goal=None, goal_bonus: float = 10.0, **kwargs):
        for key in ("exclude_current_positions_from_observation", "include_cfrc_ext_in_observation", "xml_file"):
            if key in kwargs:
                raise ValueError(f"{self.env_name} makes its own model and observation: {key} cannot be set")
        self.goal_radius = _number("goal_radius", goal_radius, 0.01, 100.0)
        self.goal_bonus = _number("goal_bonus", goal_bonus)
        self.fixed_goal = _fixed_goal(goal)
        self.goal = np.zeros(2) if self.fixed_goal is None else self.fixed_goal.copy()
        kwargs.setdefault("terminate_when_unhealthy", False)
        super().__init__(
            xml_file=self._model_file(),
            exclude_current_positions_from_observation=False,
            include_cfrc_ext_in_observation=False,
            **kwargs,
        )
        self.observation_space = Box(low=-np.inf, high=np.inf, shape=(31,), dtype=np.float64)
        self.observation_structure = {**self.observation_structure, "goal": 2}

    def _model_file(self) -> str:
        import gymnasium

        return os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "ant.xml")

    def _draw_goal(self) -> np.ndarray:
        raise NotImplementedError

    def _xy(self) -> np.ndarray:
        return self.data.body(self._main_body).xpos[:2].copy()

    def _distance(self) -> float:
        return float(np.linalg.norm(self._xy() - self.goal))

    def _get_obs(self):
        return np.concatenate((super()._get_obs(), self.goal))

    def reset_model(self):
        super().reset_model()
        self.goal = self._draw_goal() if self.fixed_goal is None else self.fixed_goal.copy()
        return self._get_obs()

    def step(self, action):
        xy_before, distance_before = self._xy(), self._distance()
        self.do_simulation(action, self.frame_skip)
        x_velocity, y_velocity = (self._xy() - xy_before) / self.dt
        distance = self._distance()
        reached = distance < self.goal_radius
        progress = (distance_before - distance) / self.dt
        goal = self.goal_bonus if reached else 0.0
        info = {
            "x_position": float(self.data.qpos[0]),
            "y_position": float(self.data.qpos[1]),
            "x_velocity": float(x_velocity),
            "y_velocity": float(y_velocity),
            "goal_x": float(self.goal[0]),
            "goal_y": float(self.goal[1]),
            "distance": distance,
            "reward_progress": progress,
            "reward_goal": goal,
            "success": int(reached),
        }
        terminated = reached or (not self.is_healthy and self._terminate_when_unhealthy)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), progress + goal, bool(terminated), False, info

    def _get_reset_info(self):
        return {
            "x_position": float(self.data.qpos[0]),
            "y_position": float(self.data.qpos[1]),
            "goal_x": float(self.goal[0]),
            "goal_y": float(self.goal[1]),
            "distance": self._distance(),
            "success": 0,
        }


class AntGoalEnv(_AntToGoal):
    """``btc/AntGoal-v0``: a goal drawn uniformly in angle and in radius in
    ``[goal_min, goal_max]``, reached within ``goal_radius`` (0.25)."""

    env_name = "btc/AntGoal-v0"

    def __init__(self, goal_min: float = 1.0, goal_max: float = 5.0, goal_radius: float = 0.25, **kwargs):
        self.goal_min = _number("goal_min", goal_min, 0.0, 1000.0)
        self.goal_max = _number("goal_max", goal_max, 0.0, 1000.0)
        if self.goal_max < self.goal_min:
            raise ValueError(f"goal_max ({goal_max!r}) must be at least goal_min ({goal_min!r})")
        super().__init__(goal_radius=goal_radius, **kwargs)

    def _draw_goal(self) -> np.ndarray:
        angle = self.np_random.uniform(0.0, 2.0 * math.pi)
        radius = self.np_random.uniform(self.goal_min, self.goal_max)
        return np.array([radius * math.cos(angle), radius * math.sin(angle)])


class AntMazeEnv(_AntToGoal):
    """``btc/AntMaze-v0``: the cross maze at ``scale``, its goal one of three drawn at
    reset, reached within ``goal_radius`` (1)."""

    env_name = "btc/AntMaze-v0"

    def __init__(self, scale: float = 1.0, goal_radius: float = 1.0, **kwargs):
        self.scale = _number("scale", scale, 0.1, 10.0)
        self.goals = np.asarray(MAZE_GOALS, dtype=np.float64) * self.scale
        super().__init__(goal_radius=goal_radius, **kwargs)

    def _model_file(self) -> str:
        return maze_model_file(self.scale)

    def _draw_goal(self) -> np.ndarray:
        return self.goals[int(self.np_random.integers(len(self.goals)))].copy()
