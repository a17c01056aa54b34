"""Sweeps: many synthesis runs of one program — seeds × settings — on a local process pool or
as Ray Tune trials, gathered into one directory with a summary.

A trial is one (settings, seed) pair.  Each runs :func:`btc.synthesize` in a worker of its
own and sends back what ``btc synth -o DIR`` writes (as bytes) plus its scores, so the
driver writes every trial's folder itself: the same code gathers results from a process
pool and from the machines of a Ray cluster.  Besides the final score (episodes 0, 1, …,
what ``btc eval`` runs), each trial's tree is scored on validation episodes that start far
from those seeds, and the best tree of the sweep is chosen by that score — never by the
final episodes, which stay an unbiased estimate.
"""

from __future__ import annotations

import csv
import itertools
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from btc.compiler import CompileError, Program
from btc.runtime.train.config import Extract, check_setting

VALIDATION_SEED = 10_000_000  # validation episode i starts from reset(seed = VALIDATION_SEED + i)


@dataclass
class Trial:
    """One run of a sweep: its settings, its seed, and how it went."""

    index: int
    seed: int
    settings: dict  # the swept settings' values for this trial
    folder: str = ""  # under the sweep's directory
    status: str = "pending"  # "ok", "stopped: …" (a stage stopped; the tree is the best so far), "error: …"
    score: dict | None = None  # the final tree's Score.as_dict() over eval_episodes
    validation: dict | None = None  # over the validation episodes
    env_steps: int = 0
    seconds: float = 0.0

    @property
    def label(self) -> str:
        return ", ".join([*(f"{k} = {v}" for k, v in self.settings.items()), f"seed = {self.seed}"])


@dataclass
class Sweep:
    """What :func:`sweep` returns: every trial (in order), the directory, and the best
    trial by validation score."""

    directory: str
    trials: list
    seconds: float = 0.0
    interrupted: bool = False
    grid: dict = field(default_factory=dict)

    @property
    def best(self) -> Trial | None:
        scored = [t for t in self.trials if t.validation is not None and t.validation["episodes"] > 0]
        return max(scored, key=lambda t: t.validation["mean"]) if scored else None

    def groups(self) -> list:
        """(settings, trials) per combination of the swept settings, in grid order."""
        out: dict = {}
        for t in self.trials:
            out.setdefault(tuple(t.settings.items()), []).append(t)
        return [(dict(k), ts) for k, ts in out.items()]


def parse_seeds(text: str) -> list:
    """``"0-9"``, ``"0,3,5"``, ``"0-2,7"`` → the seeds, in order, each once."""
    seeds: dict = {}  # insertion-ordered, each seed once
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not m:
            raise CompileError(None, f"seeds are numbers and ranges like 0-9 or 0,3,5, not '{part}'")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise CompileError(None, f"the seed range {part} is empty: write it low-high")
        if hi - lo + 1 + len(seeds) > MAX_SEEDS:
            raise CompileError(None, f"--seeds {text} names more than {MAX_SEEDS:,} seeds, each a training run: split the sweep")
        seeds.update(dict.fromkeys(range(lo, hi + 1)))
    return list(seeds)


MAX_SEEDS = 100_000  # a sweep's seeds at most (each is a whole synthesis)


def trials_of(seeds: list, grid: dict) -> list:
    """Every combination of the grid's values (in the order given), each with every seed."""
    keys = list(grid)
    combos = list(itertools.product(*(grid[k] for k in keys))) or [()]
    trials: list[Trial] = []
    for combo in combos:
        for seed in seeds:
            trials.append(Trial(len(trials), seed, dict(zip(keys, combo))))
    for t in trials:
        t.folder = folder_name(t)
    return trials


TRIAL_FOLDER = re.compile(r"\d{3,}-.*seed=\d+")  # what folder_name makes


def clear_previous(directory: str) -> None:
    """Take out what an earlier sweep wrote to ``directory`` (its trial folders, summary.csv,
    best.bt), so that a sweep run again over it (``force``) leaves none of the earlier
    trials beside its own.  Other files stay."""
    if not os.path.isdir(directory):
        return
    for name in os.listdir(directory):
        path = os.path.join(directory, name)
        if TRIAL_FOLDER.fullmatch(name) and os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path)
        elif name in ("summary.csv", "best.bt") and os.path.isfile(path):
            os.remove(path)


def folder_name(trial: Trial) -> str:
    parts = [f"{k}={v}" for k, v in trial.settings.items()] + [f"seed={trial.seed}"]
    return re.sub(r"[^A-Za-z0-9._=-]", "_", f"{trial.index:03d}-" + "-".join(parts))


def run_trial(spec: dict) -> dict:
    """One trial, in a worker: synthesize, write the outputs to a temporary directory and
    send them back as bytes, with the scores.  Never raises: a failure is its status."""
    import btc

    start = time.time()
    out: dict = {"index": spec["index"], "files": {}, "status": "ok", "score": None, "validation": None, "env_steps": 0}
    try:
        program = btc.loads(spec["source"], spec["path"])
        result = btc.synthesize(program, seed=spec["seed"], **spec["settings"])
        with tempfile.TemporaryDirectory() as tmp:
            result.save(tmp, force=True, command=spec["command"])
            for name in sorted(os.listdir(tmp)):
                with open(os.path.join(tmp, name), "rb") as f:
                    out["files"][name] = f.read()
        out["env_steps"] = result.env_steps
        if result.run.failure is not None:
            out["status"] = f"stopped: {result.run.failure.message()}"
        elif result.interrupted:
            out["status"] = "stopped: interrupted"
        if result.score is not None:
            out["score"] = result.score.as_dict()
        validation = btc.evaluate(result, episodes=spec["validation_episodes"], seed=VALIDATION_SEED)
        out["validation"] = validation.as_dict()
    except CompileError as e:  # a stopped run's tree may fail its validation for the same reason (a NaN): the stop says why
        if out["status"] == "ok":
            out["status"] = f"error: {e.message}"
    except KeyboardInterrupt:
        out["status"] = "stopped: interrupted"
    except Exception as e:  # a bug in btc: the sweep goes on and the summary says so
        out["status"] = f"error: internal error: {type(e).__name__}: {e}"
    out["seconds"] = time.time() - start
    return out


def trial_command(program: Program, seed: int, settings: dict) -> str:
    """The ``btc synth`` command that reproduces a trial on its own."""
    name = os.path.basename(program.path)
    checked = {k: check_setting(k, v) for k, v in settings.items()}  # each value as its setting's type takes it
    sets = [f"--set {k}={v.option_text() if isinstance(v, Extract) else v}" for k, v in checked.items()]
    return " ".join(["btc synth", name, f"--seed {seed}", *sets, "-o OUT"])


def sweep(
    program: Program,
    seeds: list,
    grid: dict,
    directory: str,
    *,
    workers: int | None = None,
    ray: str | None = None,
    validation_episodes: int = 100,
    on_trial: Callable[[Trial, Sweep], None] | None = None,
    **settings: Any,
) -> Sweep:
    """Run every trial and gather them into ``directory``: see :func:`btc.sweep`."""
    from btc import configure

    for values in itertools.product(*grid.values()) if grid else [()]:
        configure(program, **settings, **dict(zip(grid, values)))  # every combination is a valid run
    trials = trials_of(seeds, grid)
    result = Sweep(directory, trials, grid=grid)
    specs = [
        {
            "index": t.index,
            "path": program.path,
            "source": program.source.text,
            "seed": t.seed,
            "settings": {**settings, **t.settings},
            "validation_episodes": validation_episodes,
            "command": trial_command(program, t.seed, {**settings, **t.settings}),
        }
        for t in trials
    ]
    clear_previous(directory)
    os.makedirs(directory, exist_ok=True)
    start = time.time()

    def gathered(out: dict) -> None:
        trial = trials[out["index"]]
        folder = os.path.join(directory, trial.folder)
        os.makedirs(folder, exist_ok=True)
        for name, data in out["files"].items():
            tmp = os.path.join(folder, f".{name}.tmp")
            with open(tmp, "wb") as f:
                f.write(data)
            os.replace(tmp, os.path.join(folder, name))
        trial.status, trial.score, trial.validation = out["status"], out["score"], out["validation"]
        trial.env_steps, trial.seconds = out["env_steps"], out["seconds"]
        write_summary(result)
        if on_trial is not None:
            on_trial(trial, result)

    try:
        if ray is None:
            _on_pool(specs, workers or os.cpu_count() or 1, gathered)
        else:
            _on_ray(specs, ray, gathered)
    except KeyboardInterrupt:
        result.interrupted = True
    result.seconds = time.time() - start
    write_summary(result)
    assert program.task is not None  # configure refused a program without one
    write_best(result, program.task.name)
    return result


def _on_pool(specs: list, workers: int, gathered: Callable[[dict], None]) -> None:
    """``workers`` trials at a time, each in a fresh interpreter (``python -m btc._sweep``):
    no forked torch state, and nothing asked of the caller's main module."""
    import json
    import subprocess
    import sys
    from concurrent.futures import ThreadPoolExecutor, as_completed

    running: set = set()

    def one(spec: dict) -> dict:
        with tempfile.TemporaryDirectory() as folder:
            with open(os.path.join(folder, "spec.json"), "w") as f:
                json.dump(spec, f)
            command = [sys.executable, "-m", "btc._sweep", folder]
            with subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as process:
                running.add(process)
                _, err = process.communicate()
                running.discard(process)
            if process.returncode != 0 or not os.path.exists(os.path.join(folder, "trial.json")):
                return _lost(spec, f"the worker exited with status {process.returncode}: {err.strip()[-500:]}")
            return _unpacked(folder)

    with ThreadPoolExecutor(max_workers=max(1, min(workers, len(specs)))) as pool:
        futures = [pool.submit(one, s) for s in specs]
        try:
            for future in as_completed(futures):
                gathered(future.result())
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            for process in list(running):
                process.terminate()  # a trial ends its stage and writes its best tree, as btc synth does
            raise


REACH_SECONDS = 10.0  # how long a Ray address may take to accept a connection


def _reachable(address: str) -> None:
    """Refuse a ``host:port`` no cluster answers at: Ray itself retries it for ever."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise CompileError(None, f"--ray {address}: a Ray cluster's address is HOST:PORT (its head's GCS port, 6379 by default), or local")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=REACH_SECONDS).close()
    except OSError as e:
        raise CompileError(
            None,
            f"--ray {address}: no Ray cluster answers there ({e.strerror or e}); start one with `ray start --head`, or use --ray local",
        ) from None


def _on_ray(specs: list, address: str, gathered: Callable[[dict], None]) -> None:
    """Ray Tune trials, one CPU each, on the cluster at ``address`` ("local": start one
    on this machine).  Each trial reports its scores and its files (base64, in the result
    itself, so no storage shared between the machines is needed), gathered as each
    trial reports."""
    try:
        os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # Tune's older reporter, which verbose=0 silences
        import ray
        from ray import tune
    except ImportError:
        raise CompileError(None, "--ray needs Ray Tune: pip install 'btc[ray]'") from None

    done: set = set()

    class Gather(tune.Callback):
        def on_trial_result(self, iteration, trials, trial, result, **info):
            if "btc_trial" in result:
                out = _decoded(result["btc_trial"])
                done.add(out["index"])
                gathered(out)

    started = not ray.is_initialized()
    if started:
        import logging

        where = None if address == "local" else address
        if where is not None and where != "auto":
            _reachable(where)
        ray.init(address=where, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
    try:
        with tempfile.TemporaryDirectory() as storage:
            tuner = tune.Tuner(
                tune.with_resources(_ray_trainable, {"cpu": 1}),
                param_space={"spec": tune.grid_search(specs)},
                run_config=tune.RunConfig(storage_path=storage, name="btc-sweep", verbose=0, callbacks=[Gather()]),
            )
            results = tuner.fit()
            for r in (results[i] for i in range(len(results))):
                spec = (r.config or {}).get("spec")
                if spec is not None and spec["index"] not in done:
                    gathered(_lost(spec, r.error))
    finally:
        if started:
            ray.shutdown()


def _ray_trainable(config: dict) -> None:
    from ray import tune

    out = run_trial(config["spec"])
    tune.report({"validation_mean": out["validation"]["mean"] if out["validation"] else float("nan"), "btc_trial": _encoded(out)})


def _encoded(out: dict) -> str:
    import base64
    import json

    files = {name: base64.b64encode(data).decode() for name, data in out["files"].items()}
    return json.dumps({**out, "files": files})


def _decoded(text: str) -> dict:
    import base64
    import json

    out = json.loads(text)
    out["files"] = {name: base64.b64decode(data) for name, data in out["files"].items()}
    return out


def _pack(out: dict, folder: str) -> None:
    """A pool worker's result as a folder: its files under files/, the rest in trial.json."""
    import json

    os.makedirs(os.path.join(folder, "files"), exist_ok=True)
    for name, data in out["files"].items():
        with open(os.path.join(folder, "files", name), "wb") as f:
            f.write(data)
    with open(os.path.join(folder, "trial.json"), "w") as f:
        json.dump({k: v for k, v in out.items() if k != "files"}, f)


def _unpacked(folder: str) -> dict:
    import json

    with open(os.path.join(folder, "trial.json")) as f:
        out = json.load(f)
    files = os.path.join(folder, "files")
    out["files"] = {}
    for name in sorted(os.listdir(files)):
        with open(os.path.join(files, name), "rb") as f:
            out["files"][name] = f.read()
    return out


def _lost(spec: dict, error) -> dict:
    status = f"error: the Ray trial failed: {error}" if error else "error: the Ray trial sent nothing back"
    return {"index": spec["index"], "files": {}, "status": status, "score": None, "validation": None, "env_steps": 0, "seconds": 0.0}


SUMMARY_FIELDS = ("trial", "folder", "seed", "status", "score_mean", "score_std", "episodes", "validation_mean", "validation_std")


def write_summary(result: Sweep) -> str:
    """DIR/summary.csv: one row per trial, the swept settings as columns."""
    keys = list(dict.fromkeys(k for t in result.trials for k in t.settings))
    path = os.path.join(result.directory, "summary.csv")
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([*SUMMARY_FIELDS[:3], *keys, *SUMMARY_FIELDS[3:], "env_steps", "seconds"])
        for t in result.trials:
            s, v = t.score or {}, t.validation or {}
            w.writerow(
                [t.index, t.folder, t.seed, *(t.settings.get(k, "") for k in keys), t.status]
                + [_num(s.get("mean")), _num(s.get("std")), s.get("episodes", ""), _num(v.get("mean")), _num(v.get("std"))]
                + [t.env_steps, f"{t.seconds:.1f}"]
            )
    os.replace(tmp, path)
    return path


def _num(x) -> str:
    return "" if x is None else f"{x:.4f}"


def write_best(result: Sweep, task_name: str) -> str | None:
    """DIR/best.bt: the best trial's tree (by validation score), with a line naming it."""
    best = result.best
    if best is None:
        return None
    source = os.path.join(result.directory, best.folder, f"{task_name}.bt")
    if not os.path.exists(source):
        return None
    with open(source, encoding="utf-8") as f:
        text = f.read()
    v = best.validation
    assert v is not None  # the best is among the trials with a validation score
    note = (
        f"# The best of {len(result.trials)} trials by validation ({v['episodes']} episodes from seed {VALIDATION_SEED}: "
        f"{v['mean']:.2f} ± {v['std']:.2f}): trial {best.index}, {best.label}.\n"
    )
    path = os.path.join(result.directory, "best.bt")
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        f.write(note + text)
    os.replace(path + ".tmp", path)
    return path


def table(result: Sweep) -> str:
    """The summary for people: per combination of settings, the final score's mean ± std
    over its seeds; then the best trial by validation."""
    import numpy as np

    keys = list(result.grid)
    head = ["settings" if keys else "", "seeds", "final score (mean of seeds ± std)", "validation", "not scored"]
    rows = []
    for settings, trials in result.groups():
        label = ", ".join(f"{k} = {settings[k]}" for k in keys) or "all trials"
        ran = [t for t in trials if t.score is not None]
        means = [t.score["mean"] for t in ran]
        vals = [t.validation["mean"] for t in ran if t.validation]
        final = f"{np.mean(means):.2f} ± {np.std(means):.2f}" if means else "—"
        rows.append([label, str(len(ran)), final, f"{np.mean(vals):.2f}" if vals else "—", str(len(trials) - len(ran))])
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head, *rows]]
    best = result.best
    if best is not None:
        v = best.validation
        assert v is not None
        lines.append(f"best tree by validation: trial {best.index} ({best.label}), {v['mean']:.2f} ± {v['std']:.2f} → best.bt")
    if result.interrupted:
        pending = sum(t.status == "pending" for t in result.trials)
        stopped = sum(t.status == "stopped: interrupted" for t in result.trials)
        lines.append(
            f"interrupted: {stopped} trial{'s' * (stopped != 1)} stopped with the best tree so far, "
            f"{pending} did not finish (status pending in summary.csv)"
        )
    return "\n".join(lines)


def _stop_with_parent() -> None:
    """A pool worker whose sweep is gone (killed, so it could not stop its trials) stops
    its own trial, as the sweep's Ctrl-C would, instead of training on unwatched."""
    import signal
    import threading

    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True).start()


if __name__ == "__main__":  # a pool worker: python -m btc._sweep FOLDER (spec.json in, the result packed beside it)
    import json
    import signal
    import sys

    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM ends the running stage, like Ctrl-C
    _stop_with_parent()
    with open(os.path.join(sys.argv[1], "spec.json")) as f:
        _pack(run_trial(json.load(f)), sys.argv[1])
