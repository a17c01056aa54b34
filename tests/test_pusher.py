"""The Pusher example (examples/pusher.bt) with its shipped skills push_down and push_left
(examples/skills/)."""

from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import btc
from btc.compiler.cli import main
from btc.runtime.skills import read_manifest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "pusher.bt"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo may leave a MUJOCO_LOG.TXT in the working directory


def test_the_example_checks_with_its_shipped_skills():
    result = CliRunner().invoke(main, ["check", str(EXAMPLE)])
    assert result.exit_code == 0, result.output
    assert "reports (at each episode's end): final_distance" in result.output
    program = btc.load(EXAMPLE)
    assert list(program.skills) == ["push_down", "push_left"]
    for name, spec in program.skills.items():
        manifest = read_manifest(spec)  # the declaration as it is now, the weights it describes
        assert manifest["command"].startswith(f"btc skills examples/pusher.bt -o examples/skills --skill {name}")
        assert manifest["training"]["steps"] == spec.steps
        state = torch.load(spec.weights_path, weights_only=True)
        assert {k: list(v.shape) for k, v in state.items()} == spec.layer_shapes()
    assert {s.node.name for s in btc.derivation_graph(program).sites} == {"affine", "mix"}


def test_the_report_is_the_final_object_to_goal_distance():
    program = btc.load(EXAMPLE)
    tree = btc.loads(EXAMPLE.read_text() + "\ntree t {\n    mix([push_down(s), push_left(s)], logits = [0.0, 0.0])\n}\n", str(EXAMPLE))
    score = btc.evaluate(tree, episodes=2)
    env = program.make_env()
    obs, _ = env.reset(seed=0)
    assert list(score.metrics) == ["final_distance"]
    assert 0 < score.metrics["final_distance"][0] < 1.5
    assert np.linalg.norm(obs[17:20] - obs[20:23]) > 0.1  # the object starts away from the goal
