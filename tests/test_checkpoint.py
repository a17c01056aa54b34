"""Checkpoints and --resume (runtime/train/checkpoint.py): a PPO trainer resumed from its
state dict goes on exactly; a synthesis stopped by Ctrl-C or killed with SIGKILL, in the
search or in fine-tuning, resumes to the same tree, byte for byte; a checkpoint of another
file or other settings is refused.  Budget: about 60 s."""

import io
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from conftest import EXAMPLES
from test_ppo import CARTPOLE, PENDULUM, trainer

import btc
from btc.compiler import CompileError, load
from btc.runtime.train.ppo import PPOConfig, PPOTrainer

MINIGRID = EXAMPLES / "minigrid_empty.bt"


def minigrid_trainer(**overrides):
    from btc.compiler import lower

    prog = load(str(MINIGRID))
    cfg = PPOConfig.of(prog.synth.replace(**overrides), steps=overrides.get("search"))
    return prog, PPOTrainer(lower(prog.grammar, prog.synth.depth), prog.task, cfg)


CASES = {
    "discrete": lambda: trainer(CARTPOLE, envs=3, rollout=64, steps=1920, seed=2),
    "continuous, correlated noise, history features": lambda: trainer(PENDULUM, envs=2, rollout=150, steps=1800, noise_correlation=0.9),
    "continuous, pink noise": lambda: trainer(PENDULUM, envs=2, rollout=150, steps=1800, noise_color=1.0),
    "precondition, normalize": lambda: trainer(PENDULUM, envs=2, rollout=150, steps=1800, precondition=1, normalize=1),
    "dict observations": lambda: minigrid_trainer(envs=3, rollout=40, search=1200),
}


@pytest.mark.parametrize("case", CASES)
def test_a_trainer_resumed_from_its_state_dict_goes_on_exactly(case):
    _, first = CASES[case]()
    saved, rows = None, []
    for update in first.run():
        rows.append(repr({k: v for k, v in update.as_dict().items() if k != "seconds"}))
        if update.update == 3:
            buffer = io.BytesIO()
            torch.save(first.state_dict(), buffer)
            saved = buffer.getvalue()
    assert saved is not None and len(rows) > 4
    _, second = CASES[case]()
    state = torch.load(io.BytesIO(saved), weights_only=True)
    again = [repr({k: v for k, v in u.as_dict().items() if k != "seconds"}) for u in second.run(resume=state)]
    assert again == rows[3:]
    a, b = first.model.state_dict(), second.model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert all(torch.equal(x, y) for x, y in zip(first.critic.state_dict().values(), second.critic.state_dict().values()))


def test_an_environment_that_does_not_replay_is_refused():
    _, first = trainer(CARTPOLE, envs=2, rollout=32, steps=256)
    updates = first.run()
    next(updates)
    state = first.state_dict()
    updates.close()
    state["envs"]["obs"] += 1.0  # not where the replay brings the envs back to
    _, second = trainer(CARTPOLE, envs=2, rollout=32, steps=256)
    with pytest.raises(Exception, match="did not come back to its saved state when replayed"):
        next(second.run(resume=state))


SMALL = {
    "search": 4096,
    "finetune": 8192,
    "polish": 30000,
    "polish_population": 4,
    "polish_episodes": 1,
    "eval_episodes": 10,
    "checkpoint_every": 2,
}


def stop_at(stage: str, update: int):
    def progress(name, row):
        if name == stage and row.get("update", row.get("generation")) == update:
            raise KeyboardInterrupt

    return progress


# the annealed action temperature is the trainer's state too: a resumed search's next update samples at the saved one
@pytest.mark.parametrize(
    "stage, at, settings",
    [("search", 5, {}), ("finetune", 5, {}), ("polish", 0, {}), ("search", 5, {"action_anneal": 0.3})],
    ids=["search", "finetune", "polish", "search, annealed actions"],
)
def test_a_run_stopped_by_ctrl_c_resumes_to_the_tree_of_a_run_that_never_stopped(tmp_path, stage, at, settings):
    program = btc.load(EXAMPLES / "cartpole.bt")
    small = {**SMALL, **settings}
    whole = btc.synthesize(program, **small)
    path = tmp_path / "checkpoint.pt"
    stopped = btc.synthesize(program, progress=stop_at(stage, at), checkpoint=path, **small)
    assert stopped.interrupted and path.exists()
    seen = []
    resumed = btc.synthesize(
        program, progress=lambda name, row: seen.append((name, row.get("update"))), checkpoint=path, resume=True, **small
    )
    assert not resumed.interrupted
    if stage == "polish":  # polishing has no checkpoint of its own: it starts again from fine-tuning's tree
        assert {name for name, _ in seen} == {"polish", "final"}  # then the final evaluation's episodes
    else:  # it went on from the last checkpoint (update 4 of the stage), not from the start
        assert seen[0] == (stage, 5) and ("search" not in dict(seen) or stage == "search")
    assert btc.show(resumed) == btc.show(whole)
    assert resumed.score.returns == whole.score.returns
    (tmp_path / "a").mkdir()
    resumed.save(tmp_path / "a", force=True, command="btc synth")
    whole.save(tmp_path / "b", command="btc synth")
    assert not path.exists()  # a run that ended is done with its checkpoint
    for name in ("cartpole.bt", "extracted.bt", "graph.pt", "architectures.txt"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_a_checkpoint_of_another_file_or_other_settings_is_refused(tmp_path):
    program = btc.load(EXAMPLES / "cartpole.bt")
    path = tmp_path / "checkpoint.pt"
    btc.synthesize(program, progress=stop_at("search", 3), checkpoint=path, **SMALL)
    with pytest.raises(CompileError, match=r"other settings \(search = 4096 there, 8192 here\)"):
        btc.synthesize(program, checkpoint=path, resume=True, **{**SMALL, "search": 8192})
    edited = tmp_path / "cartpole.bt"
    edited.write_text((EXAMPLES / "cartpole.bt").read_text().replace("depth    = 3", "depth    = 3 # edited"))
    with pytest.raises(CompileError, match="another version of the input file"):
        btc.synthesize(btc.load(edited), checkpoint=path, resume=True, **SMALL)
    with pytest.raises(CompileError, match=r"written by a run of task cartpole, not acrobot: resume that task's file"):
        btc.synthesize(btc.load(EXAMPLES / "acrobot.bt"), checkpoint=path, resume=True, **SMALL)
    with pytest.raises(CompileError, match="there is no checkpoint to resume"):
        btc.synthesize(program, checkpoint=tmp_path / "none.pt", resume=True, **SMALL)
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(CompileError, match="is not a btc checkpoint"):
        btc.synthesize(program, checkpoint=path, resume=True, **SMALL)


def synth_command(out, *extra):
    options = ["--search", "12288", "--finetune", "12288", "--polish", "600", "--episodes", "10", "--set", "checkpoint_every=1"]
    return [sys.executable, "-m", "btc", "synth", str(EXAMPLES / "cartpole.bt"), "-o", str(out), *options, *extra]


def kill_when(process, checkpoint, key: str, timeout: float = 120) -> None:
    """SIGKILL ``process`` once its checkpoint holds ``key`` with a trainer state."""
    end = time.time() + timeout
    while time.time() < end and process.poll() is None:
        if checkpoint.exists():
            try:
                saved = torch.load(checkpoint, weights_only=True)["saved"]
            except Exception:  # being replaced this instant: look again
                saved = {}
            if saved.get(key, {}).get("trainer") is not None:
                process.send_signal(signal.SIGKILL)
                process.wait()
                return
        time.sleep(0.05)
    raise AssertionError(f"the run ended or timed out before its checkpoint held {key}")


def test_synth_killed_with_sigkill_in_the_search_and_in_fine_tuning_resumes_to_the_same_tree(tmp_path):
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    whole = tmp_path / "whole"
    subprocess.run(synth_command(whole), check=True, capture_output=True, env=env)
    assert not (whole / "checkpoint.pt").exists()
    out = tmp_path / "killed"
    process = subprocess.Popen(synth_command(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    kill_when(process, out / "checkpoint.pt", "search")
    assert not (out / "cartpole.bt").exists()
    process = subprocess.Popen(synth_command(out, "--resume"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    kill_when(process, out / "checkpoint.pt", "finetune")
    done = subprocess.run(synth_command(out, "--resume"), capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert not (out / "checkpoint.pt").exists()
    for name in ("cartpole.bt", "extracted.bt", "graph.pt"):
        assert (out / name).read_bytes() == (whole / name).read_bytes(), name


def test_resume_without_a_checkpoint_says_so(tmp_path):
    r = subprocess.run(synth_command(tmp_path / "empty", "--resume"), capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stderr.strip().endswith("a run writes one every checkpoint_every updates and removes it when it ends")


def test_a_stop_while_a_resumed_run_replays_its_environments_keeps_the_steps_it_resumed_from(tmp_path, monkeypatch):
    """Ctrl-C while the environments are replayed to where the checkpoint left them: the
    run has trained what the checkpoint holds, and says so (it said 0 steps)."""
    from btc.runtime.train import ppo

    program = btc.load(EXAMPLES / "cartpole.bt")
    path = tmp_path / "checkpoint.pt"
    btc.synthesize(program, progress=stop_at("search", 5), checkpoint=path, **SMALL)
    saved = torch.load(path, weights_only=False)["saved"]["search"]["trainer"]["envs"]["steps"]

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ppo._EnvState, "restore", staticmethod(interrupted))
    resumed = btc.synthesize(program, checkpoint=path, resume=True, **SMALL)
    assert resumed.interrupted and saved > 0 and resumed.run.search.env_steps == saved
