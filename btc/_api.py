"""The public API: load a program, synthesize a tree for it, score it, export it, run it.

Everything the CLI does goes through these functions; the benchmarks use nothing else.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Union

from btc.compiler import CompileError, Program, load_text
from btc.compiler import load as _load
from btc.runtime.evaluate import Score, run_episodes
from btc.runtime.task import RunError
from btc.runtime.tick import TreePolicy
from btc.runtime.train.config import SettingError, SynthConfig
from btc.runtime.tree import Tree


def load(path: str | os.PathLike) -> Program:
    """Parse and check a .bt file; a mistake raises :class:`CompileError`."""
    return _load(_path(path, "btc.load takes the path of a .bt file", " (btc.loads takes its text)"))


def _path(value: Any, what: str, hint: str = "") -> str:
    """``value`` as a path, or a TypeError that says what the argument is for."""
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{what}, a str or os.PathLike, not {type(value).__name__}{hint}")
    path = os.fspath(value)
    if not isinstance(path, str):  # a bytes path
        raise TypeError(f"{what}, a str or os.PathLike of str, not bytes")
    if not path:
        raise ValueError(f"{what}, not an empty string")
    return path


def _callback(value: Any, name: str) -> None:
    """A callback is checked where it is given, not where it is first called (mid-run)."""
    if value is not None and not callable(value):
        raise TypeError(f"{name} is called as the run goes: give a function, not {type(value).__name__}")


def loads(text: str | bytes, name: str = "<string>") -> Program:
    """Parse and check .bt source text (``bytes`` are read as a file's: UTF-8, a BOM
    allowed); ``name`` is the file name its errors show."""
    name = "<string>" if name is None else name
    if isinstance(text, bytes):
        return _load(name, text)
    if not isinstance(text, str):
        raise TypeError(f"loads takes the source text (str or bytes), not {type(text).__name__}; btc.load reads a file")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as e:  # a lone surrogate: no file could hold it
        raise ValueError(f"the source text holds {text[e.start]!r} at offset {e.start}, which no UTF-8 file can hold") from None
    return load_text(text, name)


def configure(program: Program | str | os.PathLike, *, seed: int | None = None, **settings: Any) -> SynthConfig:
    """The program's (or the file's) synth block with ``settings`` (and ``seed``)
    replaced, checked as the block is: an unknown name or a value out of range raises
    :class:`CompileError`."""
    from btc.compiler._grammar_check import check_depth, check_graph_size

    program = _program(program)
    if program.grammar is None:
        raise CompileError(None, "no grammar block: synthesis searches the trees a grammar derives", path=program.path)
    if program.task is None:
        raise CompileError(None, "no task block: synthesis needs the task to train in", path=program.path)
    if seed is not None:
        settings["seed"] = seed
    try:
        config = program.synth.replace(**settings)
    except SettingError as e:
        raise CompileError(None, e.message) from None
    check_depth(program.grammar, config.depth, "raise depth (--depth, or depth = N)")
    check_graph_size(program.grammar, config, None, " (--depth, or depth = N)")
    return config


@dataclass
class Synthesis:
    """What :func:`synthesize` returns: the program, the settings used, and the run —
    each stage's result, the final tree and its hard-tree score."""

    program: Program
    config: SynthConfig
    run: Any  # btc.runtime.train.pipeline.Run
    checkpoint: str | None = None  # the checkpoint file the run wrote, if any

    @property
    def tree(self) -> Tree:
        """The final tree (fine-tuned, polished, pruned)."""
        return self.run.tree

    @property
    def extracted(self) -> Tree:
        """The tree extraction gave (distilled, where `distill` kept the fit), before fine-tuning."""
        return self.run.extracted

    @property
    def score(self) -> Score | None:
        """The final tree's hard-tree score over ``eval_episodes`` episodes (None when the
        run was interrupted before it)."""
        return self.run.score

    @property
    def stages(self) -> list:
        """How each stage ended: its soft or hard score and what it kept (StageReport)."""
        return self.run.stages

    @property
    def metrics(self) -> list:
        """One row (a dict) per PPO update and per polishing generation, every stage."""
        from btc.compiler._outputs import metrics_rows

        return metrics_rows(self.run)

    @property
    def interrupted(self) -> bool:
        return self.run.interrupted

    @property
    def env_steps(self) -> int:
        return self.run.env_steps

    @property
    def seconds(self) -> float:
        return self.run.seconds

    def save(self, directory: str | os.PathLike, *, force: bool = False, command: str | None = None) -> list:
        """Write what ``btc synth -o DIR`` writes; returns the paths.  A directory that
        holds other files is refused unless ``force``.  ``command`` goes in the tree's
        header (default: the equivalent ``btc synth`` command).  A run that ended is
        done with its checkpoint: once the outputs are written it is removed; an
        interrupted run's stays, to be resumed."""
        from btc.compiler._outputs import check_outputs_writable, write_outputs

        directory = _path(directory, "save takes the directory to write to")
        check_output_dir(directory, force)
        check_outputs_writable(directory, self.program)
        paths = write_outputs(directory, self, command or self.command())
        if self.checkpoint is not None and not self.interrupted and os.path.exists(self.checkpoint):
            os.remove(self.checkpoint)
        return paths

    def command(self) -> str:
        """A ``btc synth`` command line that reproduces this run."""
        parts = ["btc", "synth", os.path.basename(self.program.path), "-o", "OUT"]
        for name, value in self.config.as_dict().items():
            if getattr(self.program.synth, name) != value:
                parts += ["--set", f"{name}={value.option_text() if name == 'extract' else value}"]
        return " ".join(parts)


def _count(name: str, value: Any, low: int) -> None:
    """A whole-number argument of the API (episodes, seeds, population sizes), checked as
    the command line checks its option."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{name} must be a whole number >= {low}, not {value!r}")


def check_output_dir(directory: str, force: bool, flag: str = "force=True") -> None:
    """Refuse, before anything is written, an output directory that holds other files
    (unless ``force``) or that cannot be made (a file on its path, no permission)."""
    if not force and os.path.isdir(directory) and os.listdir(directory):
        raise CompileError(None, f"{directory} is not empty: choose another directory, or pass {flag} to replace btc's files there")
    existing = os.path.abspath(directory)
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise CompileError(None, f"cannot make the output directory {directory}: {existing} is a file")
    if not os.access(existing, os.W_OK):
        raise CompileError(None, f"cannot make the output directory {directory}: {existing} is not writable")
    try:  # os.access trusts the mode bits: /proc and read-only mounts say writable
        tempfile.TemporaryFile(dir=existing).close()
    except OSError as e:
        raise CompileError(None, f"cannot make the output directory {directory}: cannot write in {existing} ({e.strerror})") from None


def synthesize(
    program: Program | str | os.PathLike,
    *,
    seed: int | None = None,
    progress: Callable[[str, dict], None] | None = None,
    on_stage: Callable[[Any], None] | None = None,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    anytime: Callable[[str, dict, Callable[[], Program]], None] | None = None,
    **settings: Any,
) -> Synthesis:
    """Search, extract, fine-tune, polish, prune and score a tree for ``program``'s task.
    Any synth setting may be given by keyword (``search=20000``, ``depth=4``); ``progress``
    is called as ``progress(stage, row)`` after every update and, with stage ``"final"``,
    as each episode of the final evaluation ends; ``on_stage(report)`` as each
    stage ends (``report.stage``, ``.soft``, ``.hard``, ``.note``, ``.line()``; the same
    reports are ``result.stages``).  Ctrl-C ends the running stage and the result holds
    the best tree so far (``.interrupted``).

    ``anytime`` is called as ``anytime(stage, row, snapshot)`` where ``progress`` is, and
    ``snapshot()`` is the program with, as its only tree, the tree the stage would hand on
    if it stopped there (the search's ``extract`` on its parameters as they are,
    fine-tuning's tree as it is, polishing's best candidate so far): ``btc.evaluate``,
    ``btc.show`` and ``btc.export`` take it.  For scoring a run as it goes (an anytime
    curve); a snapshot costs a fraction of an update, scoring it what its episodes cost,
    and neither changes the run.

    ``checkpoint``: a file the search and fine-tuning save to every ``checkpoint_every``
    updates; with ``resume=True`` the run goes on from it — it must have been written by
    a run of the same program and settings — and ends with the tree that run would have
    ended with.  :meth:`Synthesis.save` removes it once a run that ended is written."""
    from btc.compiler import lower
    from btc.compiler._outputs import btc_version
    from btc.runtime.train.checkpoint import Checkpoint, CheckpointError, identity
    from btc.runtime.train.pipeline import run

    program = _program(program)
    for value, name in ((progress, "progress"), (on_stage, "on_stage"), (anytime, "anytime")):
        _callback(value, name)
    config = configure(program, seed=seed, **settings)
    assert program.grammar is not None and program.task is not None  # configure checked both
    if resume and checkpoint is None:
        raise CompileError(None, "resume=True needs the checkpoint to resume from: checkpoint=PATH")
    saver = None
    if checkpoint is not None:
        checkpoint = _path(checkpoint, "checkpoint is the file the run saves to")
        if os.path.isdir(checkpoint):
            raise CompileError(
                None,
                f"checkpoint={checkpoint!r} is a directory: give the file to save to, e.g. {os.path.join(checkpoint, 'checkpoint.pt')!r}",
            )
        if not resume:
            check_output_dir(os.path.dirname(os.path.abspath(checkpoint)), True)
            if os.path.exists(checkpoint) and not Checkpoint.is_one(checkpoint):
                raise CompileError(
                    None,
                    f"checkpoint={checkpoint!r} holds a file that is not a btc checkpoint: give another path (it would be written over)",
                )
        digest = hashlib.sha256(program.source.text.encode()).hexdigest()
        ident = identity(digest, config, btc_version(), program.task.name)
        try:
            saver = (
                Checkpoint.load(checkpoint, ident, config.checkpoint_every)
                if resume
                else Checkpoint(checkpoint, ident, config.checkpoint_every)
            )
        except CheckpointError as e:
            raise CompileError(None, str(e)) from None
    graph = lower(program.grammar, config.depth)
    try:
        snapshots = (
            None
            if anytime is None
            else (lambda stage, row, tree: anytime(stage, row, lambda: dataclasses.replace(program, trees=[tree()])))
        )
        return Synthesis(program, config, run(graph, program.task, config, progress, on_stage, saver, snapshots), checkpoint)
    except CheckpointError as e:
        raise CompileError(None, str(e)) from None
    except RunError as e:
        raise located(e) from None


def sweep(
    program: Program | str | os.PathLike,
    seeds: list | range | str,
    out: str | os.PathLike,
    *,
    grid: dict | None = None,
    workers: int | None = None,
    ray: str | None = None,
    validation_episodes: int = 100,
    on_trial: Callable[[Any, Any], None] | None = None,
    force: bool = False,
    **settings: Any,
) -> Any:
    """Synthesize a tree for every seed (a list, a range, or text like ``"0-9"``) and every
    combination of ``grid``'s values (``{"lr": [0.01, 0.003]}``), with ``settings`` fixed,
    each trial in a worker of its own: a local process pool of ``workers`` (default: the
    machine's cores) or, with ``ray="local"`` or a cluster's address, Ray Tune trials of
    one CPU each (``pip install 'btc[ray]'``).  ``out`` gets one folder per trial (what
    ``btc synth -o`` writes), ``summary.csv`` (rewritten as each trial ends) and
    ``best.bt``, the best tree by its score on ``validation_episodes`` episodes from seed
    10,000,000 — never by the final episodes.  ``on_trial(trial, sweep)`` is called as
    each trial ends.  Returns a ``Sweep``: ``.trials`` (``.status``, ``.score``,
    ``.validation``, ``.folder``), ``.best``, ``.groups()``; ``btc.sweep_table(result)``
    is the table ``btc sweep`` prints."""
    from btc._sweep import parse_seeds
    from btc._sweep import sweep as run_sweep

    program = _program(program)
    directory = _path(out, "out is the directory the sweep writes to")
    _callback(on_trial, "on_trial")
    check_output_dir(directory, force)
    if isinstance(seeds, str):
        seeds = parse_seeds(seeds)
    if not isinstance(seeds, (list, tuple, range)):
        raise TypeError(f'seeds are a list, a range or text like "0-9", not {type(seeds).__name__}')
    seeds = list(seeds)
    if not seeds:
        raise CompileError(None, "a sweep needs at least one seed")
    for seed in seeds:
        _count("a seed", seed, 0)
        if seed >= 2**63:
            raise CompileError(None, f"a seed is a whole number below 2^63 (a 64-bit integer), not {seed}")
    if len(set(seeds)) < len(seeds):
        raise CompileError(None, "a seed is given twice: each seed is a trial, the same one would run twice")
    if workers is not None:
        _count("workers", workers, 1)
    _count("validation_episodes", validation_episodes, 1)
    if grid is not None and not isinstance(grid, dict):
        raise TypeError(f'grid maps each swept setting to its values, e.g. {{"lr": [0.01, 0.003]}}, not a {type(grid).__name__}')
    for key, values in (grid or {}).items():
        if not isinstance(values, (list, tuple, range)):
            raise TypeError(f"grid's values of '{key}' are a list of the values to try, not {type(values).__name__}")
    grid = {k: list(v) for k, v in (grid or {}).items()}
    if "seed" in grid or "seed" in settings:
        raise CompileError(None, "a sweep's seeds are its own: give them as --seeds 0-9 (seeds=...), not as the setting 'seed'")
    for key, values in grid.items():
        if not values:
            raise CompileError(None, f"the sweep's values of '{key}' are empty: give at least one")
    return run_sweep(
        program, seeds, grid, directory, workers=workers, ray=ray, validation_episodes=validation_episodes, on_trial=on_trial, **settings
    )


def sweep_table(result: Any) -> str:
    """A sweep's table for people: per combination of settings, the final score's mean ±
    std over its seeds, the validation mean, the failed trials; then the best trial."""
    from btc._sweep import Sweep, table

    if not isinstance(result, Sweep):
        raise TypeError(f"sweep_table takes what btc.sweep returned, not {type(result).__name__}")
    return table(result)


Treelike = Union[Program, "Synthesis", "Polished", str, "os.PathLike[str]"]


def _program(obj: Any, expected: str = "a btc.Program or the path of a .bt file") -> Program:
    """A program, or the one a path names; anything else is a TypeError that says what
    is ``expected``."""
    if isinstance(obj, Program):
        return obj
    if isinstance(obj, (Synthesis, Polished)):  # what one function returns, another takes
        return obj.program
    if isinstance(obj, (str, os.PathLike)):
        return load(obj)
    raise TypeError(f"expected {expected}, not {type(obj).__name__}")


def resolve(obj: Treelike, tree: str | None = None) -> tuple[Program, Tree]:
    """(program, tree) from a program (its first tree, or the one named ``tree``), a
    synthesis (its final tree), a polishing's result or a path."""
    if isinstance(obj, (Synthesis, Polished)):
        if tree is not None:
            what = "a Synthesis" if isinstance(obj, Synthesis) else "a Polished"
            raise CompileError(None, f"no tree {tree!r}: {what} holds one tree, its own; pass the program to choose among its trees")
        return obj.program, obj.tree
    program = _program(obj, "a btc.Program, a Synthesis, a Polished or the path of a .bt file")
    if not program.trees:
        raise CompileError(None, f"no tree block: write one, or run `btc synth {program.path} -o DIR` to make one", path=program.path)
    if tree is None:
        return program, program.trees[0]
    for t in program.trees:
        if t.name == tree:
            return program, t
    raise CompileError(None, f"no tree '{tree}': its trees are " + ", ".join(t.name for t in program.trees), path=program.path)


def evaluate(
    obj: Treelike,
    *,
    episodes: int = 100,
    seed: int = 0,
    env: str | None = None,
    tree: str | None = None,
    video: str | os.PathLike | None = None,
    batch: bool = True,
    cycles: bool = True,
    progress: Callable[[list, int], None] | None = None,
) -> Score:
    """Score the hard tree: episode ``i`` starts from ``reset(seed=seed + i)``.  ``env``
    runs it in another gymnasium environment of the same spaces (an id,
    ``"module:EnvId"``, or the language's env expression ``'gym("ID", size = 16)'``); ``video`` records every episode as an MP4 in that directory
    (needs the ``video`` extra).  The episodes run side by side, the tree ticked for all
    of them at once; ``batch=False`` runs them one after another (the same score exactly,
    slower; trees that call skills always do).  A MiniGrid episode of a tree without
    history features that comes back to a state it was in is played out without the
    simulator (the same score; ``cycles=False`` simulates every step).
    ``progress(returns, steps)`` is called as each episode ends, with the returns of those
    ended so far and the steps of all (not with ``video``).  The result is what ``btc eval
    --json`` prints."""
    from btc.compiler._check import check_env_override

    _count("episodes", episodes, 1)
    _count("seed", seed, 0)
    _callback(progress, "progress")
    if env is not None and not isinstance(env, str):
        raise TypeError(f"env takes a gymnasium id or the language's env expression, as text, not {type(env).__name__}")
    program, t = resolve(obj, tree)
    assert program.task is not None  # a program with a tree has a task
    if env is not None:
        program = dataclasses.replace(program, task=check_env_override(program.task, env))
        assert program.task is not None
    try:
        if video is not None:
            from btc.compiler._video import record

            video = _path(video, "video is the directory the videos go to")
            check_output_dir(video, True)  # before any episode: a directory that cannot be made
            return record(program, t, video, episodes, seed, None)
        policy = TreePolicy(program.task, t.root, strict=True)
        return run_episodes(policy, program.task, episodes, seed, batch=batch, cycles=cycles, progress=progress)
    except RunError as e:
        raise located(e) from None


def located(e: RunError) -> CompileError:
    """A mistake the episodes showed (a node's NaN, a report's missing info key, an
    observation of another shape) as the user error at its place in the source."""
    return CompileError(e.where, e.message)


def export(
    obj: Treelike,
    target: str,
    out: str | os.PathLike | None = None,
    *,
    name: str | None = None,
    tree: str | None = None,
    force: bool = False,
) -> Files:
    """The generated files ``{file name: text}`` for ``target`` (one of
    :data:`btc.TARGETS`); with ``out`` they are also written there (a directory, or for
    a one-file target a file path).  An existing file is refused unless ``force``."""
    return export_files(obj, target, out, name=name, tree=tree, force=force, words=("force=True", "out"))


def export_files(
    obj: Treelike, target: str, out: str | os.PathLike | None, *, name: str | None, tree: str | None, force: bool, words: tuple
) -> Files:
    """:func:`export`, its refusals naming ``force`` and ``out`` as ``words`` (the CLI's
    ``--force`` and ``-o``)."""
    from btc.compiler.backends import export as generate
    from btc.compiler.backends import write_files

    if name is not None and not isinstance(name, str):
        raise TypeError(f"name takes the exported module's or tree's name, as text, not {type(name).__name__}")
    program, t = resolve(obj, tree)
    if out is not None:
        out = _path(out, "out is where the files go (a directory, or a file for one file)")
    if out is not None and target == "python" and name is None and os.fspath(out).endswith(".py"):
        name = os.path.basename(os.fspath(out))[:-3]  # the module's own name, for its docstring's import
    files = Files(generate(program, t, target, name))
    if out is not None:
        files.paths = write_files(files, os.fspath(out), force, flag=words[0], option=words[1])
    return files


class Files(dict):
    """``{file name: text}``; ``.paths`` lists where they were written (empty if not)."""

    def __init__(self, files: dict[str, str]):
        super().__init__(files)
        self.paths: list[str] = []


class Policy:
    """The tick interpreter as a policy for your own gymnasium loop::

        policy = btc.Policy(btc.load("out/cartpole.bt"))
        env = gym.make("CartPole-v1")  # or policy.make_env()
        obs, _ = env.reset(seed=0); policy.reset()
        action = policy.act(obs)

    ``reset()`` at each episode's start (it clears history features), ``act(obs)`` each
    step.  Like the exported Python module's ``Policy``, ``act`` takes the observation as
    the environment gives it (a dictionary, a Discrete's integer, a tuple, a Box's array;
    the flat vector is accepted too) and returns the environment's own action: a task
    that acts through ``subset(...)`` of a discrete space gets the environment's index.

    As :func:`evaluate` does, ``act`` raises :class:`CompileError` at the node's call in
    the tree where a condition it ticks or the action it takes is NaN (saying whether the
    observation held the NaN, and the step since ``reset()``); ``strict=False`` ticks on
    as training does, a NaN condition failing."""

    def __init__(self, obj: Treelike, tree: str | None = None, *, strict: bool = True):
        self.program, self.tree = resolve(obj, tree)
        self._policy = TreePolicy(self.program.task, self.tree.root, strict=strict)
        self._steps = 0  # act() calls since reset()

    def reset(self) -> None:
        self._policy.reset()
        self._steps = 0

    def act(self, obs: Any) -> Any:
        task = self.program.task
        assert task is not None  # a program with a tree has a task
        flat = _flat_observation(task, obs)  # an observation refused here is no step
        self._steps += 1
        try:
            action = self._policy.act(flat)
        except RunError as e:
            e.when = e.when or f" at step {self._steps:,} since reset()"
            raise located(e) from None
        return task.action.env_action(action) if task.action.discrete else action

    def make_env(self, **kwargs: Any) -> Any:
        """The task's environment as gymnasium makes it (the task's ``gym(...)`` keyword
        arguments, updated by ``kwargs``, e.g. ``make_env(render_mode="human")``): its
        observations and actions are what :meth:`act` takes and returns."""
        from btc.runtime.envs import make_env

        task = self.program.task
        assert task is not None  # a program with a tree has a task
        return make_env(task.adapter, task.env_id, {**task.env_kwargs, **kwargs})


def _flat_observation(task: Any, obs: Any) -> Any:
    """One observation as the runtime's flat float vector: a dictionary, tuple or
    Discrete observation as gymnasium gives it is flattened; a vector of the task's shape
    is taken as it is."""
    from collections.abc import Mapping

    import numpy as np

    from btc.runtime.task import flatten_obs, keyed

    if isinstance(obs, Mapping):
        if not task.obs_fields:
            raise ValueError(f"{task.name} reads a Box observation, not a dictionary")
        missing = [f.key for f in task.obs_fields if f.key not in obs]
        if missing:
            raise ValueError(
                f"{task.name}'s observation has the keys {', '.join(repr(f.key) for f in task.obs_fields)}; this one has no {missing[0]!r}"
            )
        obs = flatten_obs(task.obs_fields, obs)
    elif task.obs_fields and not keyed(task.obs_fields) and np.shape(obs) != tuple(task.obs_shape):
        entries = [f for f in task.obs_fields if f.key is not None]
        if entries and (not isinstance(obs, (tuple, list)) or len(obs) != len(entries)):
            raise ValueError(f"{task.name}'s observation is a tuple of {len(entries)} entries, not {obs!r}")
        obs = flatten_obs(task.obs_fields, obs)  # a Discrete's integer, or a tuple as gymnasium gives it
    try:
        flat = np.asarray(obs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"one observation of {task.name} is {tuple(task.obs_shape)} numbers, not {obs!r}") from None
    if flat.shape != tuple(task.obs_shape):
        raise ValueError(f"one observation of {task.name} has shape {tuple(task.obs_shape)}, not {flat.shape}")
    return flat


def input_vector(program: Program | str | os.PathLike, obs: Any) -> Any:
    """What the tree's conditions read for one observation, as one float vector (numpy):
    every input of ``program``'s task, in order, its components flattened (the names
    ``btc.show`` writes, ``program.task.inputs[i].components``).  ``obs`` is the
    observation as the environment gives it: a dictionary observation as gymnasium returns
    it (e.g. MiniGrid's ``image``/``direction``/``mission``), a Discrete's integer or a
    tuple (Blackjack's), or the flat vector of them.  For training another learner on the same
    features (``benchmarks/minigrid.py``'s PPO-abs)."""
    import numpy as np

    program = _program(program)
    task = program.task
    if task is None:
        raise CompileError(None, "no task block: the input vector is the task's inputs", path=program.path)
    flat = _flat_observation(task, obs)
    values = task.input_values(flat)
    return np.concatenate([np.asarray(values[i.name], dtype=np.float64).reshape(-1) for i in task.inputs])


def show(obj: Treelike, tree: str | None = None) -> str:
    """The tree for people, as ``btc show`` prints it: conditions and actions as
    formulas over the inputs' names."""
    from btc.compiler import show_text

    program, t = resolve(obj, tree)
    return show_text(t, program.task)


# ---- the soft model and polishing, for benchmarks and experiments ------------------------
#
# What the pipeline does inside ``synthesize``, opened up one piece at a time: the derivation
# graph a grammar lowers to, its differentiable (soft) semantics as a torch module, and
# polishing alone on a tree you already have.


def derivation_graph(program: Program | str | os.PathLike, depth: int | None = None) -> Any:
    """The derivation graph that architecture search trains: ``program``'s grammar lowered
    at ``depth`` (default: the synth block's).  Its ``positions`` (one per derivation slot,
    shared between the productions that reach it), ``sites`` (node calls) and
    ``n_params()`` (ω + θ) say how large a search a grammar and depth make, before
    training anything.  A depth too small for the start symbol, or one whose graph would pass
    ``max_positions`` or ``max_parameters``, raises :class:`CompileError`."""
    from btc.compiler import lower

    program = _program(program)
    config = configure(program) if depth is None else configure(program, depth=depth)
    assert program.grammar is not None  # configure refuses a program without one
    return lower(program.grammar, config.depth)


def soft_model(
    program: Program | str | os.PathLike,
    depth: int | None = None,
    *,
    tree: Tree | str | None = None,
    temperature: float = 1.0,
    seed: int = 0,
) -> Any:
    """The soft semantics as a ``torch.nn.Module``: of ``program``'s derivation graph at
    ``depth`` (every tree the grammar derives, mixed by the architecture weights ω, node
    parameters θ initialised from ``seed``), or with ``tree`` (a :class:`Tree`, or the name
    of one of the program's trees) of that one tree, its leaves' parameters as θ.  Gates
    are sigmoids at ``temperature``.

    ``model(btc.soft_inputs(program, obs), history)`` maps a batch of observations to the
    policy value ``[batch, actions]`` (logits of discrete actions, the mean of continuous
    ones) and is differentiable in ``model.parameters()``: for timing the search's
    forward and backward passes, or for training or probing a tree by gradient yourself.
    ``history`` (needed only where nodes use ``integral``/``prev``) comes from
    :func:`history_features`.  ``model.graph`` is the derivation graph it runs."""
    from btc.runtime.train.soft import SoftGraph, graph_from_tree

    if isinstance(temperature, bool) or not isinstance(temperature, (int, float)) or not 0 < temperature < math.inf:
        raise ValueError(f"temperature must be a number > 0, not {temperature!r}")
    _count("seed", seed, 0)
    program = _program(program)
    if program.task is None:
        raise CompileError(None, "no task block: the soft model reads the task's inputs and actions", path=program.path)
    if tree is None:
        graph = derivation_graph(program, depth)
    else:
        if isinstance(tree, str):
            tree = resolve(program, tree)[1]
        graph = graph_from_tree(tree.root)
    return SoftGraph(graph, program.task, temperature, seed=seed)


def soft_inputs(program: Program, obs: Any) -> dict:
    """The task's inputs for a batch of observations ``[batch, *obs_shape]``, as torch
    tensors: the first argument of a :func:`soft_model`.  Computing them once outside a
    loop is what training does (a rollout's inputs are computed when it is stored)."""
    import numpy as np

    from btc.runtime.train.torch_ops import torch_ops

    program = _program(program)
    if program.task is None:
        raise CompileError(None, "no task block: a soft model's inputs are the task's", path=program.path)
    if not program.task.obs_fields:
        try:
            obs = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"soft_inputs takes a batch of observations (numbers), not {type(obs).__name__}") from None
        if obs.ndim == 0:
            raise ValueError("soft_inputs takes a batch of observations [batch, …], not one number")
    shape = tuple(getattr(obs, "shape", ()))
    if shape and not program.task.obs_fields and shape[1:] != program.task.obs_shape:
        raise ValueError(
            f"soft_inputs takes a batch of observations [batch, {', '.join(map(str, program.task.obs_shape))}], not {list(shape)}"
        )
    return program.task.input_values(obs, torch_ops())


def history_features(model: Any) -> Any:
    """The history features (``integral(e)``, ``prev(e)``) of a :func:`soft_model`'s node
    calls, as a stateful object: ``reset()`` at an episode's start, then each tick
    ``step(program.task.input_values(obs))`` returns ``{(site, slot): array}`` — numpy,
    for ``obs`` one observation or a batch; convert to tensors for the model's second
    argument.  Empty (``len() == 0``) when no node reads history."""
    from btc.runtime.features import HistoryFeatures

    if not hasattr(model, "graph"):
        raise TypeError(f"history_features takes a btc.soft_model(...), not {type(model).__name__}")
    return HistoryFeatures([(site.node, site.args) for site in model.graph.sites])


@dataclass
class Polished:
    """What :func:`polish` returns.  ``program`` is the input program with the polished
    tree as its only tree, so ``btc.evaluate(result.program)``, ``btc.show`` and
    ``btc.export`` take it as they take any program."""

    program: Program
    tree: Tree  # the chosen tree: the input tree if no candidate beat it
    score: Score | None  # its score on polishing's validation episodes (None: no generation ran)
    initial: Score | None  # the input tree's score on the same episodes
    env_steps: int  # environment steps polishing used, every episode counted
    history: list  # one row (a dict) per generation
    interrupted: bool = False  # Ctrl-C ended it early; the result is the best so far


def polish(
    obj: Treelike,
    steps: int,
    *,
    seed: int = 0,
    population: int | None = None,
    episodes: int | None = None,
    sigma: float | None = None,
    tree: str | None = None,
    progress: Callable[[dict], None] | None = None,
    batch: bool = True,
) -> Polished:
    """Polishing alone — the pipeline's last training stage, on a tree you already have
    (a program's first tree or the one named ``tree``, a synthesis's final tree, a path):
    the cross-entropy method on the tree's parameters within ``steps`` environment steps,
    ``population`` candidates a generation each scored by the hard tree on ``episodes``
    episodes, starting ``sigma`` wide (the ``polish_population``, ``polish_episodes`` and
    ``polish_sigma`` settings, whose defaults they take).  It never returns a tree that did worse than its input on
    its validation episodes.  ``progress(row)`` is called after every generation.  For
    comparing polishing's settings over many seeds without rerunning search.  A
    generation's candidates run side by side; ``batch=False`` runs them one at a time
    (the same result, slower)."""
    from btc.runtime.train.polish import polish as run_polish

    program, t = resolve(obj, tree)
    _callback(progress, "progress")
    given = {"polish": steps, "seed": seed, "polish_population": population, "polish_episodes": episodes, "polish_sigma": sigma}
    config = SynthConfig().replace(**{k: v for k, v in given.items() if v is not None})  # checked as the synth block checks them
    try:
        result = run_polish(
            program.task,
            t.root,
            config.polish,
            population=config.polish_population,
            episodes=config.polish_episodes,
            sigma=config.polish_sigma,
            seed=config.seed,
            progress=None if progress is None else (lambda row, now: progress(row)),
            batch=batch,
        )
    except RunError as e:
        raise located(e) from None
    polished = Tree(t.name, result.root)
    copy = dataclasses.replace(program, trees=[polished])
    return Polished(copy, polished, result.score, result.initial, result.env_steps, result.history, result.interrupted)
