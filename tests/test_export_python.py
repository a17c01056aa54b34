"""The Python export: a standalone module whose actions are the tick interpreter's."""

import ast
import re
import subprocess
import sys

import export_support as es
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, GOLDEN, golden
from hypothesis import HealthCheck, given, settings

from btc.compiler.backends import export
from btc.compiler.cli import main
from btc.runtime.tick import TreePolicy


def write_module(tmp_path, prog, tree, name):
    path = tmp_path / f"{name}.py"
    path.write_text(export(prog, tree, "python", name)[f"{name}.py"])
    return path


@pytest.mark.parametrize("name", sorted(es.hand_trees()))
def test_hand_trees_match_the_interpreter_on_10k_states_and_episodes(tmp_path, name):
    prog, tree = es.hand_trees()[name]
    module = es.import_module(write_module(tmp_path, prog, tree, name))
    es.assert_acts_as_the_interpreter(prog.task, tree, lambda states, every: es.python_actions(module, states, every))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(es.trees())
def test_random_trees_match_the_interpreter(tmp_path, pair):
    task_name, tree = pair
    prog = es.program(task_name)
    module = es.import_module(write_module(tmp_path, prog, tree, tree.name))
    states = es.random_states(prog.task, 200, seed=2)
    expected = es.reference_actions(prog.task, tree, states, reset_every=40)
    es.assert_same_actions(prog.task, expected, es.python_actions(module, states, 40))


def test_module_imports_nothing_but_numpy(tmp_path):
    prog, tree = es.hand_trees()["pendulum_pid"]
    assert imports(write_module(tmp_path, prog, tree, "policy").read_text()) == {"numpy"}


def imports(source: str) -> set:
    """The top-level packages a module's source imports."""
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module.split(".")[0])
    return imported


def test_docstring_example_runs_an_episode(tmp_path):
    prog, tree = es.hand_trees()["cartpole_hand"]
    path = write_module(tmp_path, prog, tree, "cartpole_policy")
    doc = es.import_module(path).__doc__
    example = "\n".join(line[4:] for line in doc.split("::", 1)[1].splitlines() if line.startswith("    "))
    done = subprocess.run([sys.executable, "-c", example], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == 500.0


def test_parameters_round_trip_exactly(tmp_path):
    text = es.HAND["acrobot_linear"].replace("b = [0, 0.1, 0]", "b = [0.1, 0.3333333333333333, 5e-324]")
    prog, tree = es.load_tree(text, "exact.bt")
    module = es.import_module(write_module(tmp_path, prog, tree, "exact"))
    assert module.p1_b.tobytes() == np.array([0.1, 1 / 3, 5e-324]).tobytes()


def test_golden_cartpole():
    prog, tree = es.hand_trees()["cartpole_hand"]
    golden(GOLDEN / "export" / "cartpole.py", export(prog, tree, "python")["cartpole.py"])


@pytest.fixture(scope="module")
def skilled(tmp_path_factory):
    return es.trained_skill_tree(tmp_path_factory.mktemp("skills"))


@pytest.mark.parametrize("which", ["trained", "handmade"])
def test_trees_that_mix_skills_match_the_interpreter_on_10k_states_and_episodes(tmp_path, skilled, which):
    prog, tree = skilled if which == "trained" else es.handmade_skill_tree()
    module = es.import_module(write_module(tmp_path, prog, tree, tree.name))
    es.assert_acts_as_the_interpreter(prog.task, tree, lambda states, every: es.python_actions(module, states, every), rtol=es.SKILL_RTOL)


def test_a_skill_is_written_once_in_numpy_and_computes_the_interpreters_values_bit_for_bit(tmp_path, skilled):
    prog, tree = skilled
    source = write_module(tmp_path, prog, tree, "skilled").read_text()
    assert imports(source) == {"numpy"}
    # swing is called by the input a, the mix and half; spin by the mix and half's integral
    assert source.count("SKILL_swing_W0 = ") == source.count("def skill_swing(x):") == 1
    assert source.count("skill_swing(") == 1 + 3 and source.count("skill_spin(") == 1 + 2
    policy, reference = es.import_module(tmp_path / "skilled.py").Policy(), TreePolicy(prog.task, tree.root)
    for obs in es.random_states(prog.task, 2000, seed=5):
        assert policy.value(obs).tobytes() == np.asarray(reference.value(obs), dtype=np.float64).tobytes()


def test_golden_skills():
    prog, tree = es.handmade_skill_tree()
    golden(GOLDEN / "export" / "skills.py", export(prog, tree, "python")["skills.py"])


def test_cli_writes_a_module(tmp_path):
    out = tmp_path / "policy.py"
    result = CliRunner().invoke(main, ["export", str(EXAMPLES / "cartpole_hand.bt"), "--target", "python", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output == f"wrote {out}\n"
    assert "class Policy" in out.read_text() and "from policy import Policy" in out.read_text()
    printed = CliRunner().invoke(main, ["export", str(EXAMPLES / "cartpole_hand.bt"), "-t", "python"])
    prog, tree = es.hand_trees()["cartpole_hand"]
    assert printed.output == export(prog, tree, "python")["cartpole.py"]
    assert out.read_text() == export(prog, tree, "python", "policy")["policy.py"]


def test_cli_refuses_a_name_that_is_not_an_identifier():
    result = CliRunner().invoke(main, ["export", str(EXAMPLES / "cartpole_hand.bt"), "-t", "python", "--name", "class"])
    assert result.exit_code == 1
    assert re.search(r"'class' cannot name a Python module .* pass --name NAME", result.output)
    for shadowed in ("math", "numpy"):  # found by a probe: math.py could not be imported (it shadowed the math it imports)
        result = CliRunner().invoke(main, ["export", str(EXAMPLES / "cartpole_hand.bt"), "-t", "python", "--name", shadowed])
        assert result.exit_code == 1 and f"'{shadowed}' cannot name the Python module: {shadowed}.py would shadow" in result.output


def test_the_exported_policy_refuses_an_observation_of_another_shape(tmp_path):
    """It raised numpy's IndexError for a 3-vector and a broadcast error for a 5-vector."""
    import btc

    path = tmp_path / "cartpole.py"
    path.write_text(btc.export(btc.load(EXAMPLES / "cartpole_hand.bt"), "python")["cartpole.py"])
    policy = es.import_module(path).Policy()
    with pytest.raises(ValueError, match=r"an observation of cartpole has shape \(4,\), not \(3,\)"):
        policy.act(np.zeros(3))
