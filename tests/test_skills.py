"""Skills: declared in the language, trained by ``btc skills`` (real PPO in a real
gymnasium environment), stored as state dicts with a manifest, and called in
expressions, where the soft semantics (torch) and the tick interpreter (numpy) compute
the same frozen policy.  The skills' mistakes are golden files (tests/golden/errors/skill_*)."""

import json
import shutil

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import btc
from btc.compiler import CompileError, ast
from btc.compiler._check import load_skills
from btc.compiler._parse import parse_text
from btc.compiler.cli import main
from btc.runtime.skills import SkillNet
from btc.runtime.tick import TreePolicy
from btc.runtime.train.skill_weights import SkillPolicy, load_state

SKILLS = """
skill swing {
    env     = gym("Pendulum-v1")
    input x = obs
    reward  = reward
    policy  = mlp(16, 16)
    steps   = 2048
}

skill spin {
    env    = gym("Pendulum-v1")
    reward = obs[2] * 0.1 - 0.001 * sum(act * act)
    policy = mlp(8)
    steps  = 2048
    seed   = 1
}
"""

TASK = """
task pendulum {
    env     = gym("Pendulum-v1")
    input x = obs as [cos_theta, sin_theta, theta_dot]
}
"""

GRAMMAR = """
grammar {
    BT   := fallback(Cond, Act, Act) | Act
    Cond := affine(x)
    Act  := mix([swing(x), spin(x)]) | constant()
}
"""

TREE = """
tree hand {
    mix([swing(x), spin(x)], logits = [0.5, -0.25])
}
"""


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A folder with skills.bt whose two skills are trained (skills/ beside it)."""
    folder = tmp_path_factory.mktemp("skills")
    path = folder / "skills.bt"
    path.write_text(SKILLS + TASK + GRAMMAR + TREE)
    results = btc.train_skills(path)
    return folder, results


def write(folder, text: str, name: str = "file.bt"):
    path = folder / name
    path.write_text(text)
    return path


# ---- the language -----------------------------------------------------------------------


def test_a_skill_block_parses_with_its_inputs_settings_and_span():
    module = parse_text("s.bt", SKILLS)
    block = module.items[0]
    assert isinstance(block, ast.SkillBlock) and block.name.id == "swing"
    assert [i.name.id for i in block.inputs] == ["x"]
    assert [s.name.id for s in block.settings] == ["env", "reward", "policy", "steps"]
    assert (block.span.line, block.span.col, block.span.end_line) == (2, 1, 8)


def test_a_checked_skill_is_its_declaration(tmp_path):
    program = load_skills(str(write(tmp_path, SKILLS)))
    swing, spin = program.skills["swing"], program.skills["spin"]
    assert swing.declaration() == {
        "env": {"id": "Pendulum-v1", "kwargs": {}},
        "observation": {"shape": [3], "input": "x", "expr": "obs", "shape_read": [3]},
        "action": {"low": [-2.0], "high": [2.0]},
        "reward": "reward",
        "policy": {"kind": "mlp", "hidden": [16, 16], "activation": "tanh"},
        "steps": 2048,
        "seed": 0,
    }
    assert spin.input_name == "obs" and spin.hidden == (8,) and spin.seed == 1
    assert spin.directory == str(tmp_path / "skills")
    assert swing.layer_shapes()["layers.0.weight"] == [16, 3] and swing.layer_shapes()["layers.2.weight"] == [1, 16]


def test_the_default_policy_is_a_64_64_mlp_and_dir_is_relative_to_the_file(tmp_path):
    text = 'skill s {\n    env = gym("Pendulum-v1")\n    reward = -abs(obs[2])\n    dir = "weights/here"\n}\n'
    spec = load_skills(str(write(tmp_path, text))).skills["s"]
    assert spec.hidden == (64, 64) and spec.steps == 100_000
    assert spec.weights_path == str(tmp_path / "weights" / "here" / "s.pt")


def test_a_reward_reads_the_info_by_key_or_by_bare_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo may leave a MUJOCO_LOG.TXT in the working directory
    text = """
skill forward {
    env    = gym("HalfCheetah-v5")
    reward = x_velocity - 0.1 * sum(act * act) + 0 * info["reward_ctrl"]
}
"""
    spec = load_skills(str(write(tmp_path, text))).skills["forward"]
    assert [k for k, _ in spec.info_keys] == ["reward_ctrl", "x_velocity"]
    env = spec.make_env()
    env.reset(seed=0)
    action = np.full(6, 0.5)
    _, reward, _, _, info = env.step(action)
    assert reward == pytest.approx(info["x_velocity"] - 0.1 * 6 * 0.25)
    env.close()


def test_the_environment_rewards_the_declared_expression_of_the_clipped_action(tmp_path):
    text = 'skill s {\n    env = gym("Pendulum-v1")\n    reward = 2 * reward + act[0] + 0 * next_obs[0]\n}\n'
    spec = load_skills(str(write(tmp_path, text))).skills["s"]
    env, plain = spec.make_env(), btc_env("Pendulum-v1")
    env.reset(seed=3)
    plain.reset(seed=3)
    _, reward, _, _, info = env.step(np.array([5.0]))  # clipped to 2
    _, own, _, _, _ = plain.step(np.array([2.0], dtype=np.float32))
    assert info["env_reward"] == pytest.approx(own)
    assert reward == pytest.approx(2 * own + 2.0)


def btc_env(env_id):
    import gymnasium as gym

    return gym.make(env_id)


# ---- training and the files it writes ---------------------------------------------------


def test_training_writes_a_state_dict_and_a_manifest(trained):
    folder, results = trained
    assert [r.name for r in results] == ["swing", "spin"] and not any(r.cached for r in results)
    for r in results:
        state = torch.load(r.weights, weights_only=True)
        manifest = json.loads((folder / "skills" / f"{r.name}.json").read_text())
        assert {k: list(v.shape) for k, v in state.items()} == manifest["weights"]["tensors"]
        assert manifest["format"] == "btc-skill/1" and manifest["skill"] == r.name
        assert manifest["training"]["steps"] == 2048 == manifest["declaration"]["steps"]
        assert manifest["training"]["recipe"]["rollout"] == 2048
        assert manifest["score"]["episodes"] == 10 and np.isfinite(manifest["score"]["mean"])
        assert manifest["command"].startswith("btc.train_skills(")
        assert manifest["source"]["file"] == "skills.bt"
    spin = json.loads((folder / "skills" / "spin.json").read_text())
    assert spin["declaration"]["reward"] == "obs[2] * 0.1 - 0.001 * sum(act * act)"
    assert spin["declaration"]["policy"]["hidden"] == [8]


def test_training_learns_the_declared_reward(tmp_path):
    """Real PPO: on Pendulum with the reward 'spin fast one way' a short budget already
    takes the skill far from the untrained policy (whose mean action is about 0)."""
    text = 'skill spin {\n    env = gym("Pendulum-v1")\n    reward = obs[2]\n    policy = mlp(16)\n    steps = 8192\n}\n'
    path = write(tmp_path, text)
    (result,) = btc.train_skills(path)
    untrained = SkillPolicy(load_skills(str(path)).skills["spin"])
    from btc.runtime.train.skill_ppo import score

    before, _ = score(load_skills(str(path)).skills["spin"], untrained, episodes=3)
    assert result.score["mean"] > np.mean(before) + 100


def test_an_up_to_date_skill_is_not_retrained_and_force_gives_the_same_weights(trained, tmp_path):
    folder, _ = trained
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    again = btc.train_skills(copy / "skills.bt")
    assert all(r.cached for r in again)
    before = (copy / "skills" / "spin.pt").read_bytes()
    (retrained,) = btc.train_skills(copy / "skills.bt", names=["spin"], force=True)
    assert not retrained.cached
    assert load_state(retrained.weights).keys() == load_state(str(folder / "skills" / "spin.pt")).keys()
    for k, v in load_state(retrained.weights).items():
        assert np.array_equal(v, load_state(str(folder / "skills" / "spin.pt"))[k])
    assert len(before) > 0


def test_out_writes_elsewhere(trained, tmp_path):
    folder, _ = trained
    (result,) = btc.train_skills(folder / "skills.bt", tmp_path / "elsewhere", names=["spin"])
    assert result.weights == str(tmp_path / "elsewhere" / "spin.pt") and not result.cached


# ---- using skills -----------------------------------------------------------------------


def test_a_grammar_that_mixes_skills_checks(trained):
    folder, _ = trained
    program = btc.load(folder / "skills.bt")
    assert list(program.skills) == ["swing", "spin"]
    graph = btc.derivation_graph(program)
    assert {s.node.name for s in graph.sites} == {"affine", "mix", "constant"}


def test_a_changed_declaration_is_a_located_error_at_the_call(trained, tmp_path):
    folder, _ = trained
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    path = copy / "skills.bt"
    path.write_text(path.read_text().replace("policy = mlp(8)", "policy = mlp(9)"))
    with pytest.raises(CompileError) as info:
        btc.load(path)
    assert (info.value.line, info.value.col) == (GRAMMAR_LINE, 28)
    assert "was trained for another declaration (its policy differs)" in info.value.message
    assert "btc skills" in info.value.message


GRAMMAR_LINE = (SKILLS + TASK + GRAMMAR).split("\n").index("    Act  := mix([swing(x), spin(x)]) | constant()") + 1


def test_weights_that_are_not_the_manifests_are_refused(trained, tmp_path):
    folder, _ = trained
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    shutil.copy(copy / "skills" / "swing.pt", copy / "skills" / "spin.pt")
    with pytest.raises(CompileError, match="spin.pt is not the file its manifest"):
        btc.load(copy / "skills.bt")


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda m: m.update(weights=5), "field 'weights' of {path} is 5, not an object"),
        (lambda m: m["weights"].update(sha256=None), "field 'weights.sha256' of {path} is null, not a string"),
        (lambda m: m.update(declaration=[1, 2]), "field 'declaration' of {path} is [1, 2], not an object"),
        (lambda m: m["score"].update(mean="high"), "field 'score.mean' of {path} is \"high\", not a number"),
        (lambda m: m["training"].update(steps=True), "field 'training.steps' of {path} is true, not a whole number"),
        (lambda m: m.pop("score"), "{path} has no field 'score'"),
    ],
)
def test_a_malformed_manifest_field_is_named_with_its_file(trained, tmp_path, edit, message):
    """Found by a probe: ``"weights": 5`` in a manifest was an internal error
    (AttributeError); every field btc reads is checked, and the error names the file and
    the field, at the call, for btc check as for btc.load."""
    folder, _ = trained
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    path = copy / "skills" / "spin.json"
    manifest = json.loads(path.read_text())
    edit(manifest)
    path.write_text(json.dumps(manifest))
    expected = message.format(path=path)
    with pytest.raises(CompileError) as info:
        btc.load(copy / "skills.bt")
    assert (info.value.line, info.value.col) == (GRAMMAR_LINE, 28)
    assert info.value.message == f"skill 'spin': {expected}; train it with `btc skills {copy / 'skills.bt'}`"
    result = CliRunner().invoke(main, ["check", str(copy / "skills.bt")])
    assert result.exit_code == 1 and expected in result.output and "Traceback" not in result.output


def states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-np.pi, np.pi, n)
    return np.stack([np.cos(theta), np.sin(theta), rng.uniform(-8, 8, n)], -1)


def test_the_frozen_net_is_the_trained_policys_mean_clipped(trained):
    folder, _ = trained
    program = btc.load(folder / "skills.bt")
    spec = program.skills["swing"]
    policy = SkillPolicy(spec)
    policy.load_state_dict(torch.load(spec.weights_path, weights_only=True))
    net = SkillNet.from_state(spec, load_state(spec.weights_path))
    obs = states(256)
    with torch.no_grad():
        mean = policy(torch.as_tensor(obs, dtype=torch.float32)).numpy()
    assert np.allclose(net.apply(obs), np.clip(mean, -2, 2), atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(
    theta=st.floats(-np.pi, np.pi),
    speed=st.floats(-8, 8),
    logits=st.lists(st.floats(-3, 3), min_size=2, max_size=2),
)
def test_the_soft_model_and_the_tick_interpreter_agree(trained_program, theta, speed, logits):
    program, tree = trained_program
    tree.root.params["logits"] = np.asarray(logits)
    obs = np.array([[np.cos(theta), np.sin(theta), speed]])
    model = btc.soft_model(program, tree=tree)
    with torch.no_grad():
        soft = model(btc.soft_inputs(program, obs)).double().numpy()[0]
    hard = TreePolicy(program.task, tree.root).value(obs[0])
    assert np.allclose(soft, hard, atol=1e-5)


@pytest.fixture(scope="module")
def trained_program(trained):
    folder, _ = trained
    program = btc.load(folder / "skills.bt")
    return program, program.trees[0]


def test_no_gradient_reaches_the_skills_weights_but_the_mix_learns(trained_program):
    program, _ = trained_program
    model = btc.soft_model(program)
    value = model(btc.soft_inputs(program, states(64)))
    value.sum().backward()
    names = {name for name, _ in model.named_parameters()}
    assert not any("layers" in n or "obs_mean" in n for n in names)
    mix = [p for name, p in model.named_parameters() if name.endswith(".logits")]
    assert mix and all(p.grad is not None and torch.any(p.grad != 0) for p in mix)


def test_a_skill_in_a_node_body_and_the_tree_round_trip(trained, tmp_path):
    folder, _ = trained
    text = (
        SKILLS
        + TASK
        + "action half(s: vec) {\n    return 0.5 * swing(s)\n}\n"
        + "tree t {\n    fallback {\n        seq {\n            affine(x, w = [0, 0, 1], b = 0)\n"
        + "            mix([swing(x), spin(x)], logits = [0, 1])\n        }\n        half(x)\n    }\n}\n"
    )
    shutil.copytree(folder / "skills", tmp_path / "skills")
    program = btc.load(write(tmp_path, text))
    score = btc.evaluate(program, episodes=2)
    assert np.isfinite(score.mean)
    from btc.compiler import tree_text

    assert "mix([swing(x), spin(x)], logits = [0, 1])" in tree_text(program.trees[0])
    module = btc.export(program, "python")["t.py"]  # swing at two sites, its weights once
    assert module.count("def skill_swing(x):") == 1 and module.count("skill_swing(") == 3


def test_btc_export_writes_the_skills_into_the_generated_code(trained, tmp_path):
    folder, _ = trained
    result = CliRunner().invoke(main, ["export", str(folder / "skills.bt"), "-t", "c", "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    source = (tmp_path / "hand.c").read_text()
    assert source.count("static void btc_skill_swing(") == 1 and source.count("static void btc_skill_spin(") == 1


def test_synth_copies_the_skills_beside_the_tree_it_writes(trained, tmp_path):
    folder, _ = trained
    result = btc.synthesize(btc.load(folder / "skills.bt"), search=512, finetune=0, eval_episodes=2, rollout=32)
    result.save(tmp_path / "out")
    assert (tmp_path / "out" / "skills" / "spin.pt").exists()
    again = btc.load(tmp_path / "out" / "extracted.bt")
    assert list(again.skills) == ["swing", "spin"]


# ---- the command line -------------------------------------------------------------------


def test_btc_skills_trains_reports_and_then_check_passes(tmp_path):
    path = write(tmp_path, SKILLS.split("skill spin")[0] + TASK + "grammar {\n    Act := mix([swing(x), [0]])\n}\n")
    runner = CliRunner()
    result = runner.invoke(main, ["skills", str(path), "-o", str(tmp_path / "skills")])
    assert result.exit_code == 0, result.output
    assert "skill swing: 2,048 steps in" in result.output and "over 10 episodes" in result.output
    manifest = json.loads((tmp_path / "skills" / "swing.json").read_text())
    assert manifest["command"] == f"btc skills {path} -o {tmp_path / 'skills'}"
    check = runner.invoke(main, ["check", str(path)])
    assert check.exit_code == 0, check.output
    assert "swing  Pendulum-v1, reads vec[3] (x = obs), acts vec[1], mlp(16, 16), 2,048 steps; trained:" in check.output
    again = runner.invoke(main, ["skills", str(path)])
    assert again.exit_code == 0 and "up to date" in again.output


@pytest.mark.parametrize(
    "text, message",
    [
        ('skill s {\n    env = gym("Pendulum-v1")\n    reward = act\n}\n', ":3:14: error: a reward is a real; this is vec[1]"),
        (TASK, "error: this file declares no skill"),
    ],
)
def test_btc_skills_reports_a_bad_file_without_a_traceback(tmp_path, text, message):
    result = CliRunner().invoke(main, ["skills", str(write(tmp_path, text))])
    assert result.exit_code == 1
    assert message in result.output and "Traceback" not in result.output


def test_btc_skills_names_an_unknown_skill(trained):
    folder, _ = trained
    result = CliRunner().invoke(main, ["skills", str(folder / "skills.bt"), "--skill", "jump"])
    assert result.exit_code == 1 and "no skill 'jump' in this file; its skills are swing, spin" in result.output
