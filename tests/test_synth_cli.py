"""``btc synth`` end to end: a short CartPole search whose greedy tree, read back from the
file it wrote, balances the pole (mean return ≥ 195 over 100 episodes).  Budget: about
30 s (the search takes about 15 s on one core)."""

import csv

import torch
from click.testing import CliRunner

from btc.compiler import load
from btc.compiler.cli import main
from btc.runtime.evaluate import run_episodes
from btc.runtime.tick import TreePolicy

from conftest import EXAMPLES
from strategies import TASKS


def test_a_short_cartpole_search_writes_a_tree_that_balances(tmp_path):
    out = tmp_path / "out"
    runner = CliRunner()
    result = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(out), "--steps", "30000", "--seed", "0"])
    assert result.exit_code == 0, result.output
    for name in ("graph.pt", "metrics.csv", "learning_curve.png", "architectures.txt", "cartpole.bt"):
        assert (out / name).stat().st_size > 0, name
    state = torch.load(out / "graph.pt", weights_only=True)
    assert "omega" in state and any(k.startswith("theta.") for k in state)
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and {"step", "mean_return", "arch_entropy"} <= set(rows[0])
    assert int(rows[-1]["step"]) <= 30000
    assert "seq(Cond, BT)" in (out / "architectures.txt").read_text()

    program = load(str(out / "cartpole.bt"))
    score = run_episodes(TreePolicy(program.task, program.trees[0].root), program.task, episodes=100)
    assert score.mean >= 195, score.mean
    for cmd in (["eval", str(out / "cartpole.bt"), "--episodes", "3", "--json"], ["show", str(out / "cartpole.bt")]):
        r = runner.invoke(main, cmd)
        assert r.exit_code == 0, r.output


def test_user_mistakes_are_reported(tmp_path):
    runner = CliRunner()
    no_grammar = tmp_path / "t.bt"
    no_grammar.write_text(TASKS["cartpole"])
    r = runner.invoke(main, ["synth", str(no_grammar), "-o", str(tmp_path / "o")])
    assert r.exit_code == 1 and "no grammar block" in r.output
    deep = tmp_path / "deep.bt"
    deep.write_text(TASKS["cartpole"] + "grammar {\n    BT := seq(affine(x), constant())\n}\nsynth { depth = 2 }\n")
    r = runner.invoke(main, ["synth", str(deep), "-o", str(tmp_path / "o"), "--depth", "1"])
    assert r.exit_code == 1 and "needs depth 2" in r.output and "deep.bt:7:5" in r.output
    assert not (tmp_path / "o").exists()
