"""``btc synth`` end to end: a short CartPole synthesis whose tree, read back from the
file it wrote, balances the pole (mean return ≥ 195 over 100 episodes); the same seed
gives the same file; Ctrl-C keeps the best tree so far.  Budget: about 45 s."""

import csv
import io
import re
import warnings
from pathlib import Path

import gymnasium as gym
import pytest
import torch
from click.testing import CliRunner
from conftest import EXAMPLES
from strategies import TASKS
from test_cli import _Scripted

import btc
from btc.compiler import load
from btc.compiler.cli import main
from btc.runtime.evaluate import run_episodes
from btc.runtime.tick import TreePolicy


@pytest.mark.slow
def test_a_short_cartpole_search_writes_a_tree_that_balances(tmp_path):
    out = tmp_path / "out"
    runner = CliRunner()
    args = ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(out), "--search", "30000", "--finetune", "12000", "--episodes", "100"]
    result = runner.invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "hard tree: " in result.output and "over 100 episodes" in result.output
    for name in ("graph.pt", "metrics.csv", "learning_curve.png", "architectures.txt", "extracted.bt", "cartpole.bt"):
        assert (out / name).stat().st_size > 0, name
    state = torch.load(out / "graph.pt", weights_only=True)
    assert "omega" in state and any(k.startswith("theta.") for k in state)
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and {"stage", "step", "mean_return", "arch_entropy", "temperature", "hard_mean"} <= set(rows[0])
    assert {r["stage"] for r in rows} == {"search", "finetune"}
    assert int(rows[-1]["step"]) <= 42000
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
    r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(tmp_path / "o"), "--search", "0", "--set", "search=300"])
    assert r.exit_code == 2 and r.output.endswith("\nError: --search 0 and --set search=300 disagree: give one of them\n")
    r = runner.invoke(
        main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(tmp_path / "o"), "--set", "search=-5"]
    )  # a usage error, as --search -5 is
    assert r.exit_code == 2 and r.output.endswith("\nError: Invalid value for '--set': synth setting 'search' must be >= 0\n")
    r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(tmp_path / "o"), "--set", "extract=foo"])
    assert r.exit_code == 2 and "Invalid value for '--set': expected greedy, fallback" in r.output
    (tmp_path / "stopped").mkdir()
    (tmp_path / "stopped" / "checkpoint.pt").write_bytes(b"")
    r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(tmp_path / "stopped")])
    assert r.exit_code == 1 and "holds the checkpoint of a run that stopped: go on with --resume" in r.output
    (tmp_path / "afile").write_text("")
    r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(tmp_path / "afile" / "sub"), "--search", "100"])
    assert (
        r.exit_code == 1
        and r.output == f"btc: error: cannot make the output directory {tmp_path / 'afile' / 'sub'}: {tmp_path / 'afile'} is a file\n"
    )
    if Path("/proc/self").is_dir():  # a directory whose mode bits say writable but that takes no new file: refused before training
        r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", "/proc/sub", "--search", "100"])
        assert r.exit_code == 1 and r.output.startswith("btc: error: cannot make the output directory /proc/sub: cannot write in /proc (")
        r = runner.invoke(main, ["eval", str(EXAMPLES / "cartpole_hand.bt"), "-n", "1", "--video", "/proc/vid"])
        assert r.exit_code == 1 and r.output.startswith("btc: error: cannot make the output directory /proc/vid: cannot write in /proc (")
    with pytest.raises(btc.CompileError, match="is a directory: give the file to save to"):
        btc.synthesize(EXAMPLES / "cartpole.bt", checkpoint=tmp_path, search=100)


def test_same_file_and_seed_give_the_same_tree_byte_for_byte(tmp_path):
    runner = CliRunner()
    texts = []
    for run in ("a", "b"):
        args = [
            "synth",
            str(EXAMPLES / "cartpole.bt"),
            "-o",
            str(tmp_path / run),
            "--search",
            "3000",
            "--finetune",
            "1000",
            "--polish",
            "20000",
            "--episodes",
            "5",
            "--seed",
            "4",
        ]
        result = runner.invoke(main, args)
        assert result.exit_code == 0, result.output
        texts.append((tmp_path / run / "cartpole.bt").read_text())
    assert texts[0] == texts[1]
    stages = [
        line.split(":")[0].strip()
        for line in result.stderr.splitlines()
        if not line.lstrip().startswith(("search [", "finetune [", "polish [", "final [", "training budget"))
    ]
    assert stages == ["search", "extract", "finetune", "polish", "final"], result.stderr
    polished = re.search(r"polishing ([\d,]+)\)", result.output)
    assert polished and 0 < int(polished.group(1).replace(",", "")) <= 20000
    with open(tmp_path / "b" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["stage"] for r in rows][-1] == "polish" and {"generation", "best_return", "spread"} <= set(rows[0])


def test_ctrl_c_keeps_the_best_tree_so_far(tmp_path):
    import btc

    def progress(stage, row):
        if row["step"] > 3000:
            raise KeyboardInterrupt

    synthesis = btc.synthesize(EXAMPLES / "cartpole.bt", search=20000, finetune=5000, eval_episodes=5, progress=progress)
    assert synthesis.interrupted and synthesis.run.finetuned is None and synthesis.score is None
    assert synthesis.run.search.env_steps < 20000
    synthesis.save(tmp_path)
    text = (tmp_path / "cartpole.bt").read_text()
    assert "# Interrupted during the search: this is the best tree found before the stop.\n" in text
    assert "# NOT SCORED: the run stopped before the final evaluation; `btc eval cartpole.bt --episodes 5` scores it.\n" in text
    assert load(str(tmp_path / "cartpole.bt")).trees


class _CtrlC(_Scripted):
    """Ctrl-C at the fifth step of the episode from reset(seed = 0): inside the first
    rollout of a PPO stage (its environments' seeds are 0–7), not in a selection episode."""

    def reward(self) -> float:
        if self.seed == 0 and self.t == 5:
            raise KeyboardInterrupt
        return 1.0


gym.register("btc-test/CtrlC-v0", entry_point=_CtrlC, max_episode_steps=100)


@pytest.mark.parametrize(
    ("budgets", "trained", "stages", "line"),
    [
        (
            ["--search", "2000", "--finetune", "0"],
            32,
            "search 32, extraction 0, fine-tuning 0",
            "  search: no training episode ended — interrupted",
        ),
        (
            ["--search", "0", "--finetune", "5000"],
            1032,  # 1,000 selection steps
            "search 0, extraction 0, fine-tuning 1,032",
            "finetune: hard tree 100.00 ± 0.00 over 10 episodes — kept the extracted tree: interrupted before its first update",
        ),
    ],
)
def test_ctrl_c_inside_a_rollout_counts_the_steps_it_took(tmp_path, budgets, trained, stages, line):
    """Found by a probe: a search or fine-tuning stopped inside its first rollout (Ctrl-C,
    a NaN) counted none of its steps ("trained 0 environment steps"), though its 8
    environments had taken 4 steps each; and fine-tuning's stage line blamed the budget
    ("the budget held no update and its evaluation") where Ctrl-C had stopped it."""
    source = tmp_path / "ctrl_c.bt"
    source.write_text('task t {\n    env     = gym("btc-test/CtrlC-v0")\n    input x = obs\n}\ngrammar {\n    BT := constant()\n}\n')
    r = CliRunner().invoke(main, ["synth", str(source), "-o", str(tmp_path / "out"), *budgets])
    assert r.exit_code == 130, r.output
    assert f"trained {trained:,} environment steps in " in r.stdout and f"({stages}, polishing 0)" in r.stdout
    assert f"# {trained} environment steps of training.\n" in (tmp_path / "out" / "t.bt").read_text()
    assert f"\n{line}\n" in r.stderr


def test_a_nan_before_fine_tunings_first_update_is_what_its_stage_line_blames(tmp_path):
    """Found by a probe: it said "the budget held no update and its evaluation"; and the
    extract stage's evaluation printed numpy's "invalid value encountered in sqrt" from
    btc's source, which is an internal error here."""
    from test_ppo import SHAKY

    source = tmp_path / "shaky.bt"
    source.write_text(SHAKY + "grammar {\n    BT := seq(Cond, BT) | Act\n    Cond := shaky(x)\n    Act := constant()\n}\n")
    budgets = ["--search", "0", "--finetune", "1000", "--set", "extract=fallback:0"]  # threshold 0 keeps shaky
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = CliRunner().invoke(main, ["synth", str(source), "-o", str(tmp_path / "out"), *budgets])
    assert r.exit_code == 1, r.output
    assert "— kept the extracted tree: stopped at step 116: condition 'shaky' gave nan on these states\n" in r.stderr


@pytest.mark.parametrize(("sig", "status"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_while_the_outputs_are_written_waits_until_they_are_whole(tmp_path, monkeypatch, sig, status):
    """Found by a probe: Ctrl-C (or SIGTERM) after the last stage, while the files were
    being written, left the output folder without its tree."""
    import os
    import signal

    save = btc.Synthesis.save

    def interrupted_save(self, *args, **kwargs):
        os.kill(os.getpid(), getattr(signal, sig))  # arrives in the middle of writing
        return save(self, *args, **kwargs)

    def raise_interrupt(signum, frame):  # where nothing defers it, SIGTERM fails this test, not the test run
        raise KeyboardInterrupt

    monkeypatch.setattr(btc.Synthesis, "save", interrupted_save)
    out = tmp_path / "out"
    args = ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(out), "--search", "512", "--finetune", "0", "--episodes", "2"]
    previous = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        r = CliRunner().invoke(main, args)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert r.exit_code == status, r.output
    assert load(str(out / "cartpole.bt")).trees
    assert "# NOT SCORED" not in (out / "cartpole.bt").read_text()  # the run had ended: its tree is scored
    assert "hard tree: " in r.stdout and "wrote " in r.stdout
    what = "terminated (SIGTERM)" if sig == "SIGTERM" else "interrupted"
    assert r.stderr.endswith(f"btc: {what} as the outputs were written: every file is whole\n")


@pytest.mark.parametrize(("sig", "status"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_ends_the_running_stage_and_writes_the_best_tree(tmp_path, sig, status):
    """SIGTERM (a scheduler's stop, ``kill``) is taken as Ctrl-C is: the search ends, the
    best tree so far is written with a header that says it is not scored, and the
    message says how to score it and how to go on."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-c",
        "from btc.compiler.cli import main; main()",
        "synth",
        str(EXAMPLES / "cartpole.bt"),
        "-o",
        str(out),
        "--search",
        "10000000",
        "--set",
        "checkpoint_every=1",
    ]
    err = tmp_path / "stderr"
    with open(err, "w") as stderr:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr, text=True)
        try:
            deadline = time.time() + 60
            while "search [" not in err.read_text() and time.time() < deadline and proc.poll() is None:
                time.sleep(0.2)  # until the search has started
            time.sleep(2)
            proc.send_signal(getattr(signal, sig))
            stdout, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == status, err.read_text()[-2000:]
    for name in ("graph.pt", "metrics.csv", "learning_curve.png", "architectures.txt", "extracted.bt", "cartpole.bt"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob(".*.tmp"))
    text = (out / "cartpole.bt").read_text()
    assert "# Interrupted during the search: this is the best tree found before the stop.\n" in text
    assert "# NOT SCORED: the run stopped before the final evaluation; `btc eval cartpole.bt --episodes 1000` scores it.\n" in text
    assert load(str(out / "cartpole.bt")).trees
    lines = stdout.splitlines()
    assert lines[0] == "interrupted during the search: kept the best tree found so far"
    assert "hard tree: not scored (interrupted before the final evaluation)" in lines
    assert f"to score the tree: btc eval {out / 'cartpole.bt'} --episodes 1000" in lines
    assert lines[-1] == f"to go on from the last checkpoint: btc {' '.join(cmd[3:])} --resume"
    assert (out / "checkpoint.pt").exists()
    assert "search: soft policy" in err.read_text() and "— interrupted" in err.read_text()


def test_ctrl_c_during_the_final_evaluation_still_writes_the_tree(tmp_path, monkeypatch):
    import btc
    from btc.runtime.train import pipeline

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "prune_and_evaluate", stop)
    synthesis = btc.synthesize(EXAMPLES / "cartpole.bt", search=2000, finetune=500, eval_episodes=5)
    assert synthesis.interrupted and synthesis.score is None
    synthesis.save(tmp_path)
    assert load(str(tmp_path / "cartpole.bt")).trees


def test_ctrl_c_keeps_the_best_parameters_so_far():
    import btc
    from btc.compiler import lower
    from btc.runtime.train.pipeline import search

    program = load(str(EXAMPLES / "cartpole.bt"))
    config = btc.configure(program, seed=0, search=5000)
    seen = []

    def progress(row, now):
        seen.append(row)
        if len(seen) == 3:
            raise KeyboardInterrupt

    result = search(lower(program.grammar, config.depth), program.task, config, progress)
    assert result.interrupted and len(result.history) == 3 and result.env_steps == seen[-1]["step"]
    best = max(r["mean_return"] for r in seen)
    assert best == max(r["mean_return"] for r in result.history)
    assert result.model.omega.requires_grad  # usable for fine-tuning as it is


def test_a_node_that_goes_nan_stops_synth_with_a_located_error_and_keeps_the_best_tree(tmp_path):
    from test_ppo import SHAKY

    source = tmp_path / "shaky.bt"
    source.write_text(SHAKY + "grammar {\n    BT := seq(Cond, BT) | Act\n    Cond := shaky(x)\n    Act := constant()\n}\n")
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["synth", str(source), "-o", str(out), "--search", "2000", "--finetune", "1000", "--episodes", "5"])
    assert r.exit_code == 1
    assert r.stderr.endswith(
        f"{source}:6:11: error: the search stopped at environment step 24: condition 'shaky' gave nan on these states; "
        "check the node's body for a division, log, sqrt or exp that the states reach, or bound its parameters\n"
        "    condition shaky(x: vec) {\n"
        "              ^~~~~\n"
    )
    assert "  search: no training episode ended — stopped at step 24: condition 'shaky' gave nan on these states\n" in r.stderr
    assert r.stdout.startswith("stopped during the search: kept the best tree found so far\n")
    assert "trained 24 environment steps in " in r.stdout  # those the search took before the NaN
    assert "to score the tree" not in r.stdout  # its evaluation would meet the same NaN: the error says what to fix
    text = (out / "cartpole.bt").read_text()
    assert "# Stopped: the search stopped at environment step 24: condition 'shaky' gave nan on these states." in text
    assert load(str(out / "cartpole.bt")).trees


def test_a_nan_reward_stops_synth_with_an_error_that_blames_the_environment(tmp_path):
    from test_cli import NAN_REWARD

    source = tmp_path / "nan.bt"
    source.write_text(NAN_REWARD + "grammar {\n    BT := constant()\n}\n")
    r = CliRunner().invoke(main, ["synth", str(source), "-o", str(tmp_path / "out"), "--search", "2000", "--finetune", "0"])
    assert r.exit_code == 1
    assert r.stderr.endswith(
        f"{source}: error: the search stopped at environment step 16: the environment returned nan in its reward;"
        " its steps must return numbers: fix the environment\n"
    )


# ---- progress of the final evaluation -------------------------------------------------------


def test_the_final_evaluation_reports_each_episode_as_it_ends():
    rows = []
    synthesis = btc.synthesize(
        EXAMPLES / "cartpole.bt", search=2000, finetune=0, eval_episodes=20, progress=lambda s, r: rows.append((s, r))
    )
    final = [r for stage, r in rows if stage == "final"]
    assert [r["episodes"] for r in final] == list(range(1, 21)) and {r["of"] for r in final} == {20}
    assert final[-1]["step"] == sum(synthesis.score.lengths) and final[-1]["mean_return"] == synthesis.score.mean
    assert [stage for stage, _ in rows if stage != "final"] and rows[-1][0] == "final"  # after every training row


@pytest.mark.parametrize("batch", [True, False])
def test_evaluate_reports_each_episode_as_it_ends(batch):
    seen = []
    score = btc.evaluate(EXAMPLES / "cartpole_hand.bt", episodes=4, batch=batch, progress=lambda r, n: seen.append((list(r), n)))
    assert [len(r) for r, _ in seen] == [1, 2, 3, 4]
    assert sorted(seen[-1][0]) == sorted(score.returns) and seen[-1][1] == sum(score.lengths)


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_final_evaluations_progress_is_quiet_off_a_terminal_until_it_is_slow():
    from btc.compiler._report import QUIET_FINAL, ProgressLine
    from btc.runtime.train.config import SynthConfig

    def row(n, seconds):
        return {"episodes": n, "of": 1000, "step": 500 * n, "mean_return": 500.0, "seconds": seconds}

    log = io.StringIO()
    line = ProgressLine(SynthConfig(), log)
    for n in range(1, 1001, 50):
        line("final", row(n, QUIET_FINAL * n / 1000))  # a fast evaluation: nothing
    assert log.getvalue() == ""
    for n in range(1, 1001, 50):
        line("final", row(n, QUIET_FINAL + n))  # a slow one: a line per tenth
    lines = log.getvalue().splitlines()
    assert (
        len(lines) == 10 and lines[0] == "   final [--------------------]        1/1,000 episodes  mean return   500.00  500 steps     11s"
    )
    terminal = _Terminal()
    ProgressLine(SynthConfig(), terminal)("final", row(500, 1.0))
    assert terminal.getvalue() == "\r   final [##########----------]      500/1,000 episodes  mean return   500.00  250,000 steps      1s"


def test_btc_evals_progress_line_is_drawn_on_a_terminal_and_erased(monkeypatch):
    from btc.compiler import _report

    terminal = _Terminal()
    shown = _report.EpisodeProgress(10, terminal)
    monkeypatch.setattr(_report, "REDRAW", 0.0)
    shown([1.0, 3.0], 40)
    drawn = terminal.getvalue()
    assert drawn.startswith("\r    eval [####----------------]        2/10 episodes  mean return     2.00  40 steps")
    shown.close()
    assert terminal.getvalue() == drawn + "\r" + " " * (len(drawn) - 1) + "\r"
    quiet = io.StringIO()
    off = _report.EpisodeProgress(10, quiet)
    off([1.0], 4)
    off.close()
    assert quiet.getvalue() == ""


def test_a_run_whose_stderr_reader_has_gone_finishes_and_writes_its_outputs(tmp_path):
    """``btc synth … |& head -2``: the closed pipe ended the run at its next progress line
    (exit 1, nothing written); now the progress is dropped and the run finishes."""
    import subprocess
    import sys

    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "from btc.compiler.cli import main; main()", "synth", str(EXAMPLES / "cartpole.bt")]
    cmd += ["-o", str(out), "--search", "3000", "--finetune", "1000", "--episodes", "20"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    proc.stderr.readline()
    proc.stderr.close()  # the reader goes away after the first line
    assert proc.wait(timeout=300) == 0
    assert (out / "cartpole.bt").exists() and (out / "metrics.csv").exists()


def test_a_directory_where_an_output_goes_is_refused_before_training(tmp_path):
    """With --force it was found only when the tree was written, after the whole run
    (an internal error, exit 3)."""
    runner = CliRunner()
    for name in ("cartpole.bt", "checkpoint.pt"):
        out = tmp_path / name.replace(".", "_")
        (out / name).mkdir(parents=True)
        r = runner.invoke(main, ["synth", str(EXAMPLES / "cartpole.bt"), "-o", str(out), "--search", "300", "--force"])
        assert (
            r.exit_code == 1
            and r.output == f"btc: error: {out / name} is a directory, where btc synth writes a file: move it, or choose another -o\n"
        )
