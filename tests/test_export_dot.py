"""The Graphviz export and ``btc show --format``."""

import shutil

import export_support as es
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, GOLDEN, golden

from btc.compiler import CompileError
from btc.compiler.backends import export
from btc.compiler.backends.dot import svg
from btc.compiler.cli import main

HAND = str(EXAMPLES / "cartpole_hand.bt")


def test_golden_cartpole():
    prog, tree = es.hand_trees()["cartpole_hand"]
    golden(GOLDEN / "export" / "cartpole.dot", export(prog, tree, "dot")["cartpole.dot"])


def test_bt_conventions():
    prog, tree = es.hand_trees()["pendulum_pid"]
    text = export(prog, tree, "dot")["pendulum_pid.dot"]
    assert text.count('label="?", shape=box') == 1 and text.count('label="→", shape=box') == 2
    assert 'label="1.00·cos_theta - 0.60 ≥ 0", shape=ellipse' in text
    assert 'label="act [2.00]", shape=box' in text and 'label="PID(e = [1, 0, 0] - s): act = -2.00·e.cos_theta - 12.00·e.sin_theta' in text
    assert text.count(" -> ") == 7


def test_a_tree_that_mixes_skills_shows_their_calls():
    prog, tree = es.handmade_skill_tree()
    text = export(prog, tree, "dot")["skills.dot"]
    assert "swing(s)" in text and "spin(s[2])" in text


def test_show_formats():
    assert (
        CliRunner().invoke(main, ["show", HAND, "--format", "dot"]).output
        == export(*es.hand_trees()["cartpole_hand"], "dot")["cartpole.dot"]
    )
    assert CliRunner().invoke(main, ["show", HAND]).output.startswith("cartpole (a tick that runs no action: push_left)\n? fallback")


@pytest.mark.skipif(shutil.which("dot") is not None, reason="graphviz is installed")
def test_svg_without_graphviz_says_how_to_install_it():
    result = CliRunner().invoke(main, ["show", HAND, "--format", "svg"])
    assert result.exit_code == 1
    assert "apt-get install graphviz" in result.output
    with pytest.raises(CompileError, match="Graphviz's `dot` program"):
        svg("digraph {}")


@pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz is not installed")
def test_svg_with_graphviz():
    result = CliRunner().invoke(main, ["show", HAND, "--format", "svg"])
    assert result.exit_code == 0 and "<svg" in result.output
