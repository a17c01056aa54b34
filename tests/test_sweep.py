"""``btc sweep`` (btc/_sweep.py): seeds × settings as trials on the local process pool and
on a local Ray, gathered into one directory — a folder per trial with the tree a plain
``btc synth`` of that seed and those settings gives, summary.csv, best.bt chosen by
validation episodes; a failing trial is reported and the others go on.  Budget: about 90 s."""

import csv

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

import btc
from btc._sweep import VALIDATION_SEED, parse_seeds
from btc.compiler import CompileError
from btc.compiler.cli import main

TINY = {"search": 2048, "finetune": 1024, "eval_episodes": 10}


def test_seeds_are_numbers_and_ranges():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("0,3,5") == [0, 3, 5]
    assert parse_seeds("0-2, 7, 1") == [0, 1, 2, 7]
    with pytest.raises(CompileError, match="seeds are numbers and ranges like 0-9 or 0,3,5, not 'a'"):
        parse_seeds("0,a")
    with pytest.raises(CompileError, match="the seed range 5-2 is empty: write it low-high"):
        parse_seeds("5-2")
    with pytest.raises(CompileError, match="names more than 100,000 seeds"):
        parse_seeds("0-99999999")  # at once: it sat silent, deduplicating a list


def test_a_trials_command_writes_whole_numbers_as_the_command_line_takes_them():
    from btc._sweep import trial_command

    program = btc.load(EXAMPLES / "cartpole.bt")
    command = trial_command(program, 3, {"search": 1000.0, "lr": 0.02})
    assert command == "btc synth cartpole.bt --seed 3 --set search=1000 --set lr=0.02 -o OUT"


def rows(directory):
    with open(directory / "summary.csv") as f:
        return list(csv.DictReader(f))


def test_a_pool_sweep_gathers_every_trial_and_picks_the_best_by_validation(tmp_path):
    out = tmp_path / "sweep"
    result = btc.sweep(EXAMPLES / "cartpole.bt", "0-1", out, grid={"lr": [0.01, 0.003]}, workers=2, validation_episodes=5, **TINY)
    assert [t.status for t in result.trials] == ["ok"] * 4
    table = rows(out)
    assert [(r["seed"], r["lr"]) for r in table] == [("0", "0.01"), ("1", "0.01"), ("0", "0.003"), ("1", "0.003")]
    best = max(result.trials, key=lambda t: t.validation["mean"])
    assert result.best is best and result.best.validation["seed"] == VALIDATION_SEED
    assert (out / "best.bt").read_text().startswith(f"# The best of 4 trials by validation (5 episodes from seed {VALIDATION_SEED}")
    # a trial is the run `btc synth` makes with its seed and settings
    alone = btc.synthesize(EXAMPLES / "cartpole.bt", seed=1, lr=0.003, **TINY)
    trial = result.trials[3]
    assert btc.show(out / trial.folder / "cartpole.bt") == btc.show(alone)
    assert trial.score["returns"] == alone.score.returns
    assert (
        "btc synth cartpole.bt --seed 1 --set search=2048 --set finetune=1024 --set eval_episodes=10 --set lr=0.003 -o OUT"
        in (out / trial.folder / "cartpole.bt").read_text()
    )
    text = btc.sweep_table(result)
    assert text.splitlines()[0].split("  ")[0] == "settings" and "final score (mean of seeds ± std)" in text.splitlines()[0]
    assert f"best tree by validation: trial {best.index} ({best.label})" in text
    # run again over it (force): none of the earlier trials stays beside the new one, a user's file does
    (out / "notes.txt").write_text("mine")
    again = btc.sweep(EXAMPLES / "cartpole.bt", "5", out, force=True, workers=1, validation_episodes=5, **TINY)
    assert sorted(p.name for p in out.iterdir()) == sorted(["best.bt", "notes.txt", "summary.csv", again.trials[0].folder])
    assert [r["seed"] for r in rows(out)] == ["5"]


def test_a_failing_trial_is_reported_and_the_sweep_exits_1(tmp_path):
    from test_ppo import SHAKY

    source = tmp_path / "shaky.bt"
    source.write_text(SHAKY + "grammar {\n    BT := seq(Cond, BT) | Act\n    Cond := shaky(x)\n    Act := constant()\n}\n")
    r = CliRunner().invoke(main, ["sweep", str(source), "--seeds", "0", "-o", str(tmp_path / "s"), "--set", "search=2000"])
    assert r.exit_code == 1, r.output
    assert "trial 0 (seed = 0): not scored" in r.stderr and "[1/1 done]" in r.stderr  # numbered as summary.csv numbers it
    assert "stopped: the search stopped at environment step 24: condition 'shaky' gave nan on these states" in r.stderr
    assert rows(tmp_path / "s")[0]["status"].startswith("stopped: the search stopped at environment step 24")


def test_cli_sweep_mistakes_are_reported(tmp_path):
    runner = CliRunner()
    r = runner.invoke(main, ["sweep", str(EXAMPLES / "cartpole.bt"), "--seeds", "x", "-o", str(tmp_path / "a")])
    assert r.exit_code == 2 and "Invalid value for '--seeds': seeds are numbers and ranges like 0-9 or 0,3,5, not 'x'" in r.stderr
    r = runner.invoke(main, ["sweep", str(EXAMPLES / "cartpole.bt"), "--seeds", "0", "--set", "gamma=0.9,1.5", "-o", str(tmp_path / "b")])
    assert r.exit_code == 2 and "Invalid value for '--set': synth setting 'gamma' must be between 0 and 1" in r.stderr
    r = runner.invoke(main, ["sweep", str(EXAMPLES / "cartpole.bt"), "--seeds", "0", "--set", "lr=0.1,0.1", "-o", str(tmp_path / "b")])
    assert r.exit_code == 2 and "lr=0.1,0.1 names 0.1 twice: each value is a trial of every seed" in r.stderr  # it ran one trial twice
    r = runner.invoke(
        main, ["sweep", str(EXAMPLES / "cartpole.bt"), "--seeds", "0", "--set", "lr=0.1", "--set", "lr=0.2", "-o", str(tmp_path / "b")]
    )
    assert r.exit_code == 2 and "lr is given twice (0.1 and 0.2): give it once" in r.stderr  # the last one won
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "x").write_text("")
    r = runner.invoke(main, ["sweep", str(EXAMPLES / "cartpole.bt"), "--seeds", "0", "-o", str(tmp_path / "c")])
    assert r.exit_code == 1 and "is not empty" in r.stderr and "pass --force to replace" in r.stderr  # the option, not the API's force=True


def test_a_ray_sweep_runs_tune_trials_and_gathers_the_same_trees(tmp_path):
    pytest.importorskip("ray.tune")
    pool, ray = tmp_path / "pool", tmp_path / "ray"
    btc.sweep(EXAMPLES / "cartpole.bt", [0, 1], pool, validation_episodes=5, **TINY)
    result = btc.sweep(EXAMPLES / "cartpole.bt", [0, 1], ray, ray="local", validation_episodes=5, **TINY)
    assert [t.status for t in result.trials] == ["ok", "ok"]
    for t in result.trials:
        for name in ("cartpole.bt", "extracted.bt", "graph.pt"):
            assert (ray / t.folder / name).read_bytes() == (pool / t.folder / name).read_bytes(), name
    assert [r["validation_mean"] for r in rows(ray)] == [r["validation_mean"] for r in rows(pool)]


def test_sigterm_stops_a_sweep_as_ctrl_c_does(tmp_path):
    """SIGTERM ended the sweep at once, its workers training on unwatched and nothing
    written; now its trials stop, the summary is written and the exit status is 143."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    cmd = [sys.executable, "-c", "from btc.compiler.cli import main; main()", "sweep", str(EXAMPLES / "cartpole.bt")]
    cmd += ["--seeds", "0-1", "--workers", "2", "--set", "search=10000000", "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and proc.poll() is None:
            children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
            if len(children) >= 2:  # both trials' workers have started
                break
            time.sleep(0.2)
        time.sleep(2)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, stderr[-2000:]
    assert [r["status"] for r in rows(out)] == ["pending", "pending"]


def test_a_ray_address_no_cluster_answers_at_is_refused(tmp_path):
    """Ray retries such an address for ever (a probe gave up after 8 minutes)."""
    pytest.importorskip("ray")
    with pytest.raises(CompileError, match=r"--ray 127.0.0.1:1: no Ray cluster answers there \(Connection refused\)"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0], tmp_path / "s", ray="127.0.0.1:1", **TINY)
    with pytest.raises(CompileError, match="a Ray cluster's address is HOST:PORT"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0], tmp_path / "t", ray="nowhere", **TINY)
