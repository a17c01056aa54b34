"""btc/HalfCheetahHurdle-v0 (runtime/mujoco_envs.py), a task's ``report`` metrics, and the
HalfCheetah hurdle example with its shipped skills (examples/skills/).  The reports'
mistakes are golden files (tests/golden/errors/report_*)."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from click.testing import CliRunner

import btc
from btc.compiler import CompileError
from btc.compiler.cli import main
from btc.runtime import mujoco_envs
from btc.runtime.skills import read_manifest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "halfcheetah_hurdle.bt"
HURDLE = "btc/HalfCheetahHurdle-v0"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo may leave a MUJOCO_LOG.TXT in the working directory


def hurdle_geoms(env) -> list:
    model = env.unwrapped.model
    names = [model.geom(i).name for i in range(model.ngeom)]
    return [(model.geom_pos[i].copy(), model.geom_size[i].copy()) for i, n in enumerate(names) if n.startswith("hurdle")]


# ---- the environment --------------------------------------------------------------------


def test_the_id_is_registered_by_import_btc_with_halfcheetahs_limit():
    assert HURDLE in gym.registry and gym.spec(HURDLE).max_episode_steps == 1000
    env = gym.make(HURDLE)
    assert env.observation_space.shape == (20,) and env.action_space.shape == (6,)
    geoms = hurdle_geoms(env)
    assert [float(p[0]) for p, _ in geoms] == [3.0, 7.0, 11.0]
    for pos, size in geoms:
        assert pos[2] == pytest.approx(0.2) and size == pytest.approx([0.05, 1.0, 0.03])
    assert env.unwrapped.target.tolist() == [12.0, 0.0, 0.5]
    env.close()


def test_hurdles_and_height_scale_are_in_the_generated_model():
    env = gym.make(HURDLE, hurdles=6, height_scale=2.0)
    geoms = hurdle_geoms(env)
    assert [float(p[0]) for p, _ in geoms] == [3.0, 7.0, 11.0, 15.0, 19.0, 23.0]
    assert all(size[2] == pytest.approx(0.06) for _, size in geoms)
    assert env.unwrapped.target[0] == 24.0
    text = mujoco_envs.hurdle_xml(9, 7.5)
    assert text.count('name="hurdle') == 9 and 'size="0.05 1 0.225"' in text and 'pos="36 0 0.5"' in text
    assert mujoco_envs.model_file(9, 7.5) == mujoco_envs.model_file(9, 7.5)  # one file per content
    env.close()


def test_bad_keywords_are_refused_at_make():
    with pytest.raises(ValueError, match="hurdles must be a whole number"):
        gym.make(HURDLE, hurdles=-1)
    with pytest.raises(ValueError, match="height_scale must be a number above 0"):
        gym.make(HURDLE, height_scale=0)


def test_the_observation_is_halfcheetahs_and_the_hurdle_and_target_distances():
    env, plain = gym.make(HURDLE), gym.make("HalfCheetah-v5")
    obs, info = env.reset(seed=3)
    own, _ = plain.reset(seed=3)
    assert np.allclose(obs[:17], own)  # the same reset noise, the same model but for the hurdles
    x = env.unwrapped.data.qpos[0]
    foot = env.unwrapped.data.body("bfoot").xpos[0]
    assert obs[17] == pytest.approx(3.0 - foot) == info["next_hurdle_dx"]
    assert obs[18] == pytest.approx(x) and obs[19] == pytest.approx(12.0 - x)
    obs, _, _, _, info = env.step(np.zeros(6, dtype=np.float32))
    for key in ("x_position", "x_velocity", "z_position", "z_velocity", "reward_ctrl", "hurdles_cleared", "distance_to_target"):
        assert key in info
    assert info["success"] == 0
    env.close()
    plain.close()


def test_reaching_the_target_terminates_with_success_and_the_goal_bonus():
    """Scripted: the cheetah is put just before the target, moving forward."""
    env = gym.make(HURDLE)
    env.reset(seed=0)
    inner = env.unwrapped
    qpos, qvel = inner.init_qpos.copy(), inner.init_qvel.copy()
    qpos[0], qvel[0] = 10.8, 4.0
    inner.set_state(qpos, qvel)
    steps, terminated, info, reward = 0, False, {}, 0.0
    while not terminated and steps < 20:
        _, reward, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
        steps += 1
        assert not truncated
    assert terminated and info["success"] == 1 and info["reward_goal"] == 100.0
    assert info["distance_to_target"] < 1.0 and info["hurdles_cleared"] == 2  # the back foot is before the last
    assert reward == pytest.approx(info["x_velocity"] + info["reward_ctrl"] + 100.0)
    env.close()


def test_a_hurdle_collides_with_the_cheetah():
    """Scripted: with the back shin inside a 10x hurdle (a bar from below the floor to
    0.5 m), MuJoCo reports contacts between the hurdle and the cheetah and pushes it out."""
    import mujoco

    env = gym.make(HURDLE, hurdles=1, height_scale=10.0)
    env.reset(seed=0)
    inner = env.unwrapped
    qpos = inner.init_qpos.copy()
    qpos[0] = 3.4  # the back shin's body at x = 3.06, z = 0.45
    inner.set_state(qpos, inner.init_qvel.copy())
    mujoco.mj_forward(inner.model, inner.data)
    hurdle = inner.model.geom("hurdle0").id
    touching = {int(c.geom1) for c in inner.data.contact[: inner.data.ncon] if c.geom2 == hurdle}
    touching |= {int(c.geom2) for c in inner.data.contact[: inner.data.ncon] if c.geom1 == hurdle}
    assert inner.model.geom("bshin").id in touching
    env.close()


# ---- reports ----------------------------------------------------------------------------

CARTPOLE = """
task cartpole {
    env     = gym("CartPole-v1")
    input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]
    actions = [push_left, push_right]
    success = episode_return >= 475
    report  final_angle = abs(x[2])
    report  length = episode_length
    report  half = episode_return / 2
}

tree hand {
    fallback {
        seq {
            affine(x, w = [0.1, 0.5, 10, 2], b = 0)
            constant(a = [0, 1])
        }
        constant(a = [1, 0])
    }
}

tree lazy {
    constant(a = [1, 0])
}
"""


def test_reports_parse_check_and_evaluate_on_the_last_observation(tmp_path):
    program = btc.loads(CARTPOLE)
    assert [r.name for r in program.task.reports] == ["final_angle", "length", "half"]
    score = btc.evaluate(program, episodes=5, seed=0, tree="lazy")
    assert list(score.metrics) == ["final_angle", "length", "half"]
    assert score.metrics["length"] == score.lengths and score.metrics["half"] == [r / 2 for r in score.returns]
    env = gym.make("CartPole-v1")  # replay episode 0: the report is |angle| of its last observation
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        obs, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
    assert score.metrics["final_angle"][0] == pytest.approx(abs(obs[2]))
    assert score.metric("length") == (pytest.approx(np.mean(score.lengths)), pytest.approx(np.std(score.lengths)))
    data = score.as_dict()
    assert data["metrics"]["half"]["values"] == [r / 2 for r in score.returns]
    assert "metrics" not in btc.evaluate(btc.load(ROOT / "examples" / "cartpole_hand.bt"), episodes=1).as_dict()


def test_reports_read_the_last_steps_info():
    text = """
task cheetah {
    env     = gym("btc/HalfCheetahHurdle-v0", hurdles = 1)
    input s = obs
    report  final_x = obs[18]
    report  x = x_position
    report  cleared = info["hurdles_cleared"]
}
tree still { constant(a = [0, 0, 0, 0, 0, 0]) }
"""
    score = btc.evaluate(btc.loads(text), episodes=2)
    assert score.mean_length == 1000.0
    assert score.metrics["final_x"] == pytest.approx(score.metrics["x"]) and score.metrics["cleared"] == [0.0, 0.0]


def test_btc_eval_prints_the_reports_and_json_holds_them(tmp_path):
    path = tmp_path / "c.bt"
    path.write_text(CARTPOLE)
    runner = CliRunner()
    result = runner.invoke(main, ["eval", str(path), "--episodes", "3"])
    assert result.exit_code == 0, result.output
    assert "success rate 100.0%; final_angle " in result.output and "length 500.00 ± 0.00, half 250.00 ± 0.00" in result.output
    result = runner.invoke(main, ["eval", str(path), "--episodes", "3", "--json", "--env", 'gym("CartPole-v1", max_episode_steps = 200)'])
    data = json.loads(result.output)
    assert data["metrics"]["length"] == {"mean": 200.0, "std": 0.0, "values": [200.0] * 3}
    result = runner.invoke(main, ["check", str(path)])
    assert "reports (at each episode's end): final_angle, length, half" in result.output


def test_a_report_reads_no_history_and_no_parameter():
    with pytest.raises(CompileError, match="unknown name 'w' in report 'r'"):
        btc.loads(CARTPOLE.replace("report  half = episode_return / 2", "report  r = w"))


# ---- the example ------------------------------------------------------------------------


def test_the_example_checks_with_its_shipped_skills():
    result = CliRunner().invoke(main, ["check", str(EXAMPLE)])
    assert result.exit_code == 0, result.output
    assert "reports (at each episode's end): final_x, hurdles_cleared" in result.output
    program = btc.load(EXAMPLE)
    assert list(program.skills) == ["forward", "jump"]
    for name, spec in program.skills.items():
        manifest = read_manifest(spec)  # the declaration as it is now, the weights it describes
        assert manifest["command"].startswith(f"btc skills examples/halfcheetah_hurdle.bt -o examples/skills --skill {name}")
        assert manifest["training"]["steps"] == spec.steps
        state = torch.load(spec.weights_path, weights_only=True)
        assert {k: list(v.shape) for k, v in state.items()} == spec.layer_shapes()
    assert {s.node.name for s in btc.derivation_graph(program).sites} == {"affine", "mix"}
    score = btc.evaluate(program, episodes=1, tree="paper")  # the skills run, in numpy, in the hurdle environment
    assert score.episodes == 1 and list(score.metrics) == ["final_x", "hurdles_cleared"]


def test_checking_the_hurdle_example_prints_no_mujoco_deprecation(capfd):
    """MuJoCo 4 deprecates gymnasium's <compiler settotalmass>: every model compile printed
    "WARNING: compiler attribute 'settotalmass' is deprecated …" on stderr."""
    from btc.runtime.envs import _mujoco_warning

    btc.load(EXAMPLE).make_env().close()
    gym.make("HalfCheetah-v5").close()  # gymnasium's own id, once btc has made an env
    assert "settotalmass" not in capfd.readouterr().err
    _mujoco_warning("another warning")
    assert capfd.readouterr().err == "WARNING: another warning\n\n"
