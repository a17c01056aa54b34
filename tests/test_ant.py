"""btc/AntGoal-v0 and btc/AntMaze-v0 (runtime/ant_envs.py): the paper's Ant tasks."""

import math
from pathlib import Path

import export_support as es
import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch
from click.testing import CliRunner
from export_support import needs_gcc

import btc
from btc.compiler.cli import main
from btc.runtime import ant_envs
from btc.runtime.skills import read_manifest

GOAL, MAZE = "btc/AntGoal-v0", "btc/AntMaze-v0"
STILL = np.zeros(8, dtype=np.float32)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo may leave a MUJOCO_LOG.TXT in the working directory


def walls(env) -> list:
    model = env.unwrapped.model
    return [(model.geom_pos[i].copy(), model.geom_size[i].copy()) for i in range(model.ngeom) if model.geom(i).name.startswith("wall")]


def put(env, x: float, y: float) -> None:
    """Puts the torso at (x, y), at rest."""
    inner = env.unwrapped
    qpos = inner.init_qpos.copy()
    qpos[:2] = x, y
    inner.set_state(qpos, inner.init_qvel.copy())


def test_the_ids_are_registered_with_the_papers_limits_and_observe_alike():
    assert gym.spec(GOAL).max_episode_steps == 500 and gym.spec(MAZE).max_episode_steps == 1000
    plain = gym.make("Ant-v5", include_cfrc_ext_in_observation=False)
    for env_id in (GOAL, MAZE):
        env = gym.make(env_id)
        assert env.observation_space.shape == (31,) and env.action_space.shape == (8,)
        obs, info = env.reset(seed=4)
        own, _ = plain.reset(seed=4)
        assert np.allclose(obs[2:29], own)  # what a skill trained on Ant-v5 reads
        assert obs[:2] == pytest.approx(env.unwrapped.data.qpos[:2])
        assert obs[29:] == pytest.approx([info["goal_x"], info["goal_y"]])
        assert info["distance"] == pytest.approx(math.dist(obs[:2], obs[29:]))
        env.close()
    plain.close()


def test_the_random_goal_is_uniform_in_angle_and_radius_and_seeded():
    env = gym.make(GOAL)
    goals = np.array([env.reset(seed=i)[0][29:] for i in range(300)])
    radii, angles = np.linalg.norm(goals, axis=1), np.arctan2(goals[:, 1], goals[:, 0])
    assert radii.min() >= 1.0 and radii.max() <= 5.0 and 2.7 < radii.mean() < 3.3
    assert np.histogram(angles, bins=4, range=(-math.pi, math.pi))[0].min() > 50
    assert np.array_equal(env.reset(seed=7)[0], env.reset(seed=7)[0])
    fixed = gym.make(GOAL, goal=[3, -1])
    assert fixed.reset(seed=0)[0][29:].tolist() == [3.0, -1.0]
    env.close()
    fixed.close()


def test_the_maze_has_twelve_walls_scaled_with_its_goals():
    env = gym.make(MAZE)
    assert len(walls(env)) == 12
    goals = {tuple(env.reset(seed=i)[0][29:]) for i in range(30)}
    assert goals == {(6.0, 6.0), (6.0, -6.0), (12.0, 0.0)}
    big = gym.make(MAZE, scale=1.5)
    assert {tuple(big.reset(seed=i)[0][29:]) for i in range(30)} == {(9.0, 9.0), (9.0, -9.0), (18.0, 0.0)}
    for model, scale in ((env, 1.0), (big, 1.5)):  # every length scales, the walls' thickness does not
        for (pos, size), (x, y, hx, hy) in zip(walls(model), ant_envs.maze_walls(scale)):
            half = ant_envs.WALL_HALF_HEIGHT
            assert pos.tolist() == pytest.approx([x, y, half]) and size.tolist() == pytest.approx([hx, hy, half])
    assert ant_envs.maze_walls(1.5)[1][0] == pytest.approx(1.5 * 14 + ant_envs.WALL_HALF_THICKNESS)  # the east end
    assert ant_envs.maze_model_file(1.5) == ant_envs.maze_model_file(1.5)  # one file per content
    env.close()
    big.close()


def test_the_corridors_are_open_and_the_walls_close_the_cross():
    """Inside a wall box means outside the cross: the start, the goals and the corridors'
    middles are in no wall; the straight line from the start to (6, 6) crosses one."""

    def in_wall(x: float, y: float) -> bool:
        return any(abs(x - wx) <= hx and abs(y - wy) <= hy for wx, wy, hx, hy in ant_envs.maze_walls())

    for point in [(0, 0), (6, 6), (6, -6), (12, 0), (6, 0), (-1.5, 1.5), (13.5, -1.5), (7.5, 7.5)]:
        assert not in_wall(*point), point
    assert any(in_wall(t * 6, t * 6) for t in np.linspace(0, 1, 200))
    assert in_wall(0, 2.3) and in_wall(3.8, 5) and in_wall(6, 8.3) and in_wall(14.3, 0) and in_wall(-2.3, 0)


def test_a_wall_collides_with_the_ant():
    env = gym.make(MAZE)
    env.reset(seed=0)
    put(env, 0.0, 2.0)  # the torso against the west arm's north wall
    inner = env.unwrapped
    mujoco.mj_forward(inner.model, inner.data)
    wall = {inner.model.geom(f"wall{i}").id for i in range(12)}
    assert any(int(c.geom1) in wall or int(c.geom2) in wall for c in inner.data.contact[: inner.data.ncon])
    env.close()

    def thrown_north(env_id: str) -> float:
        """The torso's largest y when thrown north at 5 m/s from the origin."""
        env = gym.make(env_id)
        env.reset(seed=0)
        inner = env.unwrapped
        qpos, qvel = inner.init_qpos.copy(), inner.init_qvel.copy()
        qvel[1] = 5.0
        inner.set_state(qpos, qvel)
        top = max(env.step(STILL)[4]["y_position"] for _ in range(40))
        env.close()
        return top

    assert thrown_north(GOAL) > 2.0 > thrown_north(MAZE)  # the wall's face is at y = 2


def test_reaching_the_goal_terminates_with_success_and_the_bonus():
    env = gym.make(GOAL, goal=[0.3, 0.0])
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(STILL)
    assert not terminated and info["success"] == 0 and reward == pytest.approx(info["reward_progress"])
    put(env, 0.2, 0.0)
    _, reward, terminated, truncated, info = env.step(STILL)
    assert terminated and not truncated and info["success"] == 1 and info["distance"] < 0.25
    assert reward == pytest.approx(info["reward_progress"] + 10.0) and info["reward_goal"] == 10.0
    env.close()


def test_the_return_is_the_distance_covered_over_dt():
    env = gym.make(GOAL, goal=[4, 4])
    _, info = env.reset(seed=1)
    start, total = info["distance"], 0.0
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, reward, terminated, _, info = env.step(rng.uniform(-1, 1, 8).astype(np.float32))
        total += reward
        assert not terminated  # turning over does not end it
    assert total * env.unwrapped.dt == pytest.approx(start - info["distance"])
    env.close()


@pytest.mark.parametrize(
    "env_id, kwargs, message",
    [
        (GOAL, {"goal_min": -1}, "goal_min must be a finite number at least 0"),
        (GOAL, {"goal_min": 3, "goal_max": 2}, "goal_max"),
        (GOAL, {"goal": [1]}, "goal must be none or a list"),
        (GOAL, {"xml_file": "x.xml"}, "xml_file cannot be set"),
        (MAZE, {"scale": 0}, "scale must be a finite number at least 0.1"),
        (MAZE, {"exclude_current_positions_from_observation": True}, "makes its own model"),
    ],
)
def test_bad_keywords_are_refused_at_make(env_id, kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, **kwargs)


# ---- the examples and their shipped skills ----------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SKILLS = ["up", "down", "left", "right"]


@pytest.mark.parametrize("example", ["ant_goal", "ant_maze"])
def test_the_examples_check_with_the_four_shipped_skills(example):
    result = CliRunner().invoke(main, ["check", str(EXAMPLES / f"{example}.bt")])
    assert result.exit_code == 0, result.output
    program = btc.load(EXAMPLES / f"{example}.bt")
    assert list(program.skills) == SKILLS
    for name, spec in program.skills.items():
        assert Path(spec.weights_path) == EXAMPLES / "skills" / f"{name}.pt"  # both files share the weights
        manifest = read_manifest(spec)  # the declaration as it is now, the weights it describes
        assert manifest["command"].startswith(f"btc skills examples/ant_goal.bt -o examples/skills --skill {name}")
        assert manifest["training"]["steps"] == spec.steps
        state = torch.load(spec.weights_path, weights_only=True)
        assert {k: list(v.shape) for k, v in state.items()} == spec.layer_shapes()
    assert {s.node.name for s in btc.derivation_graph(program).sites} == {"affine", "mix"}
    assert program.trees[0].name == "manhattan" and program.trees[0].n_params == 3 * 3 + 4 * 4


def test_each_skill_walks_along_its_axis():
    """A tree that runs one skill throughout, towards a goal far away: the torso ends far
    along the skill's axis and near it across."""
    text = (EXAMPLES / "ant_goal.bt").read_text()
    for i, (name, axis, sign) in enumerate([("up", 0, 1), ("down", 0, -1), ("left", 1, 1), ("right", 1, -1)]):
        logits = ", ".join("20" if j == i else "0" for j in range(4))
        tree = btc.loads(
            f"{text}\ntree only {{ mix([up(s), down(s), left(s), right(s)], logits = [{logits}]) }}\n", str(EXAMPLES / "ant_goal.bt")
        )
        env = gym.make(GOAL, goal=[100, 100])
        policy = btc.Policy(tree, tree="only")
        obs, _ = env.reset(seed=0)
        policy.reset()
        for _ in range(200):
            obs, *_ = env.step(policy.act(obs))
        along, across = sign * obs[axis], obs[1 - axis]
        assert along > 10.0 and abs(across) < 0.3 * along, (name, obs[:2])
        env.close()


def test_the_hand_tree_reaches_goals_with_the_skills():
    """Along x, then along y: 6 of episodes 0-9 reach the goal (measured; the others turn
    the Ant over when a skill reverses it at speed), and it ends closer than it starts."""
    score = btc.evaluate(btc.load(EXAMPLES / "ant_goal.bt"), tree="manhattan", episodes=10)
    assert score.success_rate >= 0.5 and score.metric("final_distance")[0] < 1.5


@needs_gcc
def test_the_ant_tree_exported_to_c_with_its_four_skills_compiles_and_acts_as_the_interpreter(tmp_path):
    program = btc.load(EXAMPLES / "ant_goal.bt")
    tree = program.trees[0]
    files = btc.export(program, "c", tree="manhattan", name="ant")
    for name in SKILLS:
        assert files["ant.c"].count(f"static void btc_skill_{name}(const double *x, double *out)") == 1
    driver = es.CDriver(tmp_path, {"ant": (program.task, files)})  # -std=c99 -Wall -Wextra -Werror -pedantic
    es.assert_acts_as_the_interpreter(program.task, tree, lambda states, every: driver.actions("ant", states, every), rtol=es.SKILL_RTOL)
