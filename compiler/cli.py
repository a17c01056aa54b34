"""The ``btc`` command line.

Exit status: 0 success, 1 a mistake in the user's input (reported as
``file:line:col: error: …``), 2 a usage error (click's), 3 an internal error of btc,
130 / 143 a command that Ctrl-C / SIGTERM ended (``btc synth`` still writes its best tree).
Warnings (``file:line:col: warning: …``) change none of these.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
import os
import shlex
import signal
import sys
import threading
import traceback

import click

from btc import __version__

from ._source import CompileError

EXIT_USER = 1
EXIT_INTERNAL = 3
EXIT_SIGINT = 128 + 2  # the shell's status for a process that Ctrl-C ended
EXIT_SIGTERM = 128 + 15


class Terminated(KeyboardInterrupt):
    """SIGTERM during ``btc synth``, raised where Ctrl-C's KeyboardInterrupt would be, so
    that every stage treats the two alike: the running stage ends, the best tree so far
    is written."""


@contextlib.contextmanager
def signals_deferred():
    """While inside, Ctrl-C and SIGTERM are noted, not raised: the outputs of a run are
    written whole whenever the signal comes (the tree, its header, the logs).  Yields a
    dict that holds ``"signal"`` once one came; outside the main thread, nothing changes."""
    got: dict = {}
    if threading.current_thread() is not threading.main_thread():
        yield got
        return

    def note(signum, frame):
        got.setdefault("signal", signum)

    previous = {sig: signal.signal(sig, note) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield got
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def sigterm_as_interrupt():
    """While inside, SIGTERM raises :class:`Terminated` in the main thread; yields a dict
    that holds ``"signal"`` once one came.  Only the first is caught: a second SIGTERM
    ends the process at once (the outputs are written atomically)."""
    got: dict = {}
    if threading.current_thread() is not threading.main_thread():
        yield got
        return

    def handler(signum, frame):
        got["signal"] = signum
        signal.signal(signal.SIGTERM, previous)
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield got
    finally:
        signal.signal(signal.SIGTERM, previous)


def fail(message: str) -> None:
    raise CompileError(None, message)


def _our_dirs() -> tuple:
    """Where btc's own modules are, installed or in a checkout (btc.compiler and btc.runtime
    live in their own folders)."""
    import btc
    import btc.compiler
    import btc.runtime

    return tuple(os.path.dirname(os.path.abspath(str(m.__file__))) + os.sep for m in (btc, btc.compiler, btc.runtime))


_LIBRARIES = ("torch", "numpy", "click", "lark", "jinja2", "stable_baselines3")  # raising inside these is btc's doing


def _environment_frame(e: BaseException) -> str | None:
    """``file:line`` of the environment's code that raised ``e`` — the innermost frame
    below btc's own that belongs neither to btc nor to the libraries it computes with
    (gymnasium's wrappers, an environment's module) — or None: btc's bug."""
    frames = traceback.extract_tb(e.__traceback__)
    ours = _our_dirs()
    below = []
    for frame in reversed(frames):  # innermost first, up to btc's own code
        if os.path.abspath(frame.filename).startswith(ours):
            break
        below.append(frame)
    for frame in below:
        parts = set(os.path.normpath(frame.filename).split(os.sep))
        if not parts & set(_LIBRARIES):
            return f"{os.path.basename(frame.filename)}:{frame.lineno}, in {frame.name}"
    return None


def reports_errors(fn):
    """Turn a CompileError into its report on stderr and exit status 1; an unexpected
    exception into a one-line internal error (BTC_DEBUG=1 shows the traceback)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except CompileError as e:
            click.echo(e.report(), err=True)
            sys.exit(EXIT_USER)
        except Terminated:
            click.echo("btc: terminated (SIGTERM)", err=True)
            sys.exit(EXIT_SIGTERM)
        except KeyboardInterrupt:
            click.echo("btc: interrupted", err=True)
            sys.exit(EXIT_SIGINT)
        except (click.exceptions.Exit, click.ClickException, SystemExit):
            raise
        except Exception as e:  # a bug in btc, or the user's environment raised: say which, briefly
            if os.environ.get("BTC_DEBUG"):
                traceback.print_exc()
            where = _environment_frame(e)
            if where is not None:
                click.echo(
                    f"btc: error: the environment raised {type(e).__name__}: {e} (at {where}; BTC_DEBUG=1 shows the traceback)", err=True
                )
                sys.exit(EXIT_USER)
            click.echo(f"btc: internal error: {type(e).__name__}: {e} (set BTC_DEBUG=1 for the traceback)", err=True)
            sys.exit(EXIT_INTERNAL)

    return wrapper


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(version=__version__, prog_name="btc")
def main():
    """btc, a behavior tree compiler.

    Write a task, a grammar of behavior trees and node definitions in a .bt file;
    btc synthesizes a tree for it, scores it, prints it and generates code for it.

    \b
    Examples:
      btc check examples/cartpole.bt
      btc synth examples/cartpole.bt -o out
      btc eval out/cartpole.bt --episodes 1000
      btc show out/cartpole.bt
      btc export out/cartpole.bt --target c -o build/
    """
    if not isinstance(sys.stderr, GoneQuiet):
        sys.stderr = GoneQuiet(sys.stderr)


class GoneQuiet:
    """stderr that goes quiet once its reader has gone (``btc synth … |& head``): the
    progress and the messages are dropped, the run goes on and writes its outputs (a
    closed pipe ended the run at its next progress line, with nothing written)."""

    def __init__(self, stream):
        self._stream, self._gone = stream, False

    def write(self, text: str) -> int:
        if not self._gone:
            try:
                return self._stream.write(text)
            except (BrokenPipeError, ValueError):  # the pipe is closed / the stream is
                self._gone = True
        return len(text)

    def flush(self) -> None:
        if not self._gone:
            try:
                self._stream.flush()
            except (BrokenPipeError, ValueError):
                self._gone = True

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _warn(warnings: list) -> None:
    """Print each warning's report on stderr; the exit status does not change."""
    for w in warnings:
        click.echo(w.report(), err=True)


def _load(path: str):
    import btc

    return btc.load(path)


def _tree(program, name: str | None):
    import btc

    return btc._api.resolve(program, name)[1]


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--settings", "list_settings", is_flag=True, help="Also list every synth setting: its value here, default, range and meaning."
)
@reports_errors
def check(file, list_settings):
    """Check FILE and describe it: the task, its inputs, the grammar, and the size of
    the derivation graph at the depth bound.

    \b
    Examples:
      btc check examples/cartpole.bt
      btc check examples/pendulum.bt --settings
    """
    from . import lower
    from ._describe import describe_program, describe_settings

    program = _load(file)
    _warn(program.warnings)
    graph = lower(program.grammar, program.synth.depth) if program.grammar else None
    click.echo(describe_program(program, graph))
    if list_settings:
        click.echo(describe_settings(program.synth))


@main.command("settings")
@reports_errors
def settings_():
    """List every synth setting: type, default, range and meaning (Markdown).

    \b
    Example:
      btc settings
    """
    from btc.runtime.train.config import settings_table

    click.echo(settings_table(), nl=False)


def _extract_option(ctx, param, value):
    if value is None:
        return None
    from btc.runtime.train.config import Extract, SettingError

    try:
        return Extract.parse(value)
    except SettingError as e:
        raise click.BadParameter(e.message) from None


def _set_option(ctx, param, values):
    """``--set KEY=VALUE``, repeatable: {key: value as text}."""
    out = {}
    for item in values:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise click.BadParameter(f"expected KEY=VALUE, got '{item}'")
        if key.strip() in out:
            raise click.BadParameter(f"{key.strip()} is given twice ({out[key.strip()]} and {value.strip()}): give it once")
        out[key.strip()] = value.strip()
    return out


def _setting_values(texts: dict) -> dict:
    """--set's texts as the settings' values ('20000' → 20000, '3e-4' → 0.0003)."""
    from btc.runtime.train.config import Extract, SettingError, check_setting, spec

    values = {}
    for key, text in texts.items():
        try:
            s = spec(key)
        except SettingError as e:
            raise click.BadParameter(e.message, param_hint="'--set'") from None
        if s.type is Extract:
            values[key] = text
        else:
            number = text.replace("_", "")
            try:
                values[key] = int(number) if number.lstrip("+-").isdigit() else float(number)
            except ValueError:
                raise click.BadParameter(f"synth setting '{key}' takes a number, not '{text}'", param_hint="'--set'") from None
        try:  # a value out of its range is a usage error too (exit 2), as it is for --search
            check_setting(key, values[key])
        except SettingError as e:
            raise click.BadParameter(e.message, param_hint="'--set'") from None
    return values


def _reproducible_command(argv: list) -> str:
    """The command line with ``-o OUT`` for its output options: what reproduces the run
    (the same bytes whatever the output directory was called)."""
    out, skip = ["btc"], False
    for arg in argv:
        if skip:
            skip = False
        elif arg in ("-o", "--out"):
            skip = True
        elif arg in ("--force", "--resume") or arg.startswith("-o") and len(arg) > 2 or arg.startswith("--out="):
            continue
        else:
            out.append(arg)
    return shlex.join([*out, "-o", "OUT"])


CHECKPOINT = "checkpoint.pt"  # in btc synth's output directory


def _directory(ctx, param, value):
    """``-o -`` is standard output elsewhere; here it would make a directory named '-'."""
    if value == "-":
        raise click.BadParameter("'-' is standard output, but this command writes a directory of files: give the directory's name")
    return value


out_option = click.option(
    "-o",
    "out",
    required=True,
    type=click.Path(file_okay=False),
    callback=_directory,
    help="Output directory (refused if it holds files, unless --force).",
)  # btc synth's and btc sweep's


def _non_finite_error(failure, path: str) -> CompileError:
    """A stage stopped by a non-finite value, as a user error at the node to blame (the
    definition; a stdlib node's is in the stdlib) or at the file."""
    node = failure.node
    hint = "; check the node's body for a division, log, sqrt or exp that the states reach, or bound its parameters"
    if node is None:
        hint = "; check the task's inputs and the environment"
        if failure.what.startswith("the environment returned"):
            hint = "; its steps must return numbers: fix the environment"
    return CompileError(None if node is None else node.where, failure.message() + hint, path=path)


def _resume_command(argv: list) -> str:
    """This command with --resume (and without --force): what goes on from its checkpoint."""
    args = [a for a in argv if a not in ("--force", "--resume")]
    return shlex.join(["btc", *args, "--resume"])


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@out_option
@click.option("--force", is_flag=True, help="Write into a non-empty output directory, replacing btc's files there.")
@click.option("--resume", is_flag=True, help="Go on from DIR/checkpoint.pt, left by a killed or interrupted run of the same command.")
@click.option("--seed", default=None, type=click.IntRange(min=0), help="Random seed (default: the synth block's).")
@click.option("--search", default=None, type=click.IntRange(min=0), help="Budget of the search stage, in environment steps.")
@click.option("--finetune", default=None, type=click.IntRange(min=0), help="Budget of fine-tuning, in environment steps; 0 skips it.")
@click.option("--polish", default=None, type=click.IntRange(min=0), help="Budget of polishing, in environment steps; 0 skips it.")
@click.option("--depth", default=None, type=click.IntRange(min=1), help="Derivation-graph depth bound (default: the synth block's).")
@click.option(
    "--extract",
    default=None,
    callback=_extract_option,
    metavar="METHOD",
    help="greedy, fallback, or fallback:THRESHOLD[:ascending|descending] (default: the synth block's).",
)
@click.option("--episodes", default=None, type=click.IntRange(min=1), help="Episodes of the final hard-tree evaluation (default 1000).")
@click.option(
    "--set",
    "sets",
    multiple=True,
    callback=_set_option,
    metavar="KEY=VALUE",
    help="Any synth setting (repeatable), e.g. --set lr=0.003; `btc settings` lists them.",
)
@reports_errors
def synth(file, out, force, resume, seed, search, finetune, polish, depth, extract, episodes, sets):
    """Synthesize a behavior tree for FILE's task from its grammar: search the derivation
    graph with PPO (architecture weights and node parameters), extract a discrete tree
    (the paper's Algorithm 1, or greedy), fine-tune its parameters while the gates anneal
    to the hard semantics, polish them with the cross-entropy method scored by the hard
    tree itself, drop the nodes that never run, and score the hard tree.

    The training budget is the sum of three stages' budgets, each in environment steps:
    --search, --finetune and --polish (every episode counts, evaluations included).

    Writes DIR/<task>.bt (the task and the tree: `btc eval`, `btc show` and `btc export`
    read it; its header records the command, every setting that differs from the
    defaults, btc's version and FILE's sha256), DIR/extracted.bt (the tree before
    fine-tuning), the trained graph (graph.pt), metrics.csv and learning_curve.png for
    every stage, and the likeliest productions per position (architectures.txt).  Ctrl-C
    or SIGTERM ends the running stage and writes the best tree so far, not scored (exit
    status 130, or 143 for SIGTERM).  The same file and seed give the same tree, byte for
    byte.

    While it runs, the search and fine-tuning save DIR/checkpoint.pt every
    checkpoint_every updates; a run killed at any moment (or stopped by Ctrl-C) goes on
    from there with the same command and --resume, and ends with the same tree as a run
    that never stopped.  A run that ends removes its checkpoint.

    \b
    Examples:
      btc synth examples/cartpole.bt -o out
      btc synth examples/cartpole.bt -o out --search 20000 --finetune 5000
      btc synth examples/pendulum.bt -o out --seed 1 --extract fallback:0.2
      btc synth examples/mountaincar.bt -o out --set polish_sigma=0.3 --force
      btc synth examples/mountaincar.bt -o out --set polish_sigma=0.3 --resume
      btc eval out/cartpole.bt --episodes 1000
    """
    import btc

    from ._report import ProgressLine, summary_text

    if not resume:
        if not force and os.path.exists(os.path.join(out, CHECKPOINT)):
            raise CompileError(
                None, f"{out} holds the checkpoint of a run that stopped: go on with --resume, or pass --force to start afresh without it"
            )
        btc._api.check_output_dir(out, force, "--force")  # before any training: the checkpoint goes there
    program = btc.load(file)
    if program.task is not None:  # before training; Synthesis.save checks it again
        from ._outputs import check_outputs_writable

        check_outputs_writable(out, program, (CHECKPOINT,))
    overrides = _setting_values(sets)
    named = {"search": search, "finetune": finetune, "polish": polish, "depth": depth, "extract": extract, "eval_episodes": episodes}
    for key, given in {**named, "seed": seed}.items():
        if given is not None and key in overrides and overrides[key] != given:
            option = "--episodes" if key == "eval_episodes" else f"--{key}"
            raise click.UsageError(f"{option} {given} and --set {key}={overrides[key]} disagree: give one of them")
    overrides.update({k: v for k, v in named.items() if v is not None})
    set_seed = overrides.pop("seed", None)  # --set seed=N works like --seed N
    seed = set_seed if seed is None else seed
    config = btc.configure(program, seed=seed, **overrides)
    from ._warnings import program_warnings

    _warn(program_warnings(program, config))
    click.echo(
        f"training budget {config.total_steps:,} environment steps: search {config.search:,}, "
        f"fine-tuning {config.finetune:,}, polishing {config.polish:,}",
        err=True,
    )
    line = ProgressLine(config)
    with sigterm_as_interrupt() as got:
        try:
            result = btc.synthesize(
                program,
                seed=seed,
                progress=line,
                on_stage=line.stage_ended,
                checkpoint=os.path.join(out, CHECKPOINT),
                resume=resume,
                **overrides,
            )
        finally:
            line.close()
    with signals_deferred() as late:  # a signal now waits until every file is written
        paths = result.save(out, force=True, command=_reproducible_command(sys.argv[1:]))
        click.echo(summary_text(result, paths, _resume_command(sys.argv[1:])))
    if result.run.failure is not None:
        raise _non_finite_error(result.run.failure, program.path)
    if result.interrupted:
        sys.exit(EXIT_SIGTERM if got else EXIT_SIGINT)
    if late:
        terminated = late["signal"] == signal.SIGTERM
        click.echo(
            f"btc: {'terminated (SIGTERM)' if terminated else 'interrupted'} as the outputs were written: every file is whole", err=True
        )
        sys.exit(EXIT_SIGTERM if terminated else EXIT_SIGINT)


def _finite_json(value):
    """JSON has no NaN or infinity: a non-finite number (a report's, a return's) is null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_json(v) for v in value]
    return value


@main.command("skills")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "out",
    default=None,
    type=click.Path(file_okay=False),
    callback=_directory,
    help="Write the weights here (default: each skill's dir, skills/ beside FILE).",
)
@click.option("--skill", "names", multiple=True, metavar="NAME", help="Train only this skill (repeatable).")
@click.option("--force", is_flag=True, help="Retrain skills whose weights are up to date.")
@reports_errors
def skills_(file, out, names, force):
    """Train the skills FILE declares (skill NAME { … } blocks): PPO on each skill's
    environment with its declared reward, for its declared steps, then score it (the
    declared reward's return over 10 episodes, acting with the policy's mean).

    Writes NAME.pt (the policy's state dict: torch.load(…, weights_only=True)) and
    NAME.json (its manifest: declaration, shapes, reward, steps, score and this command)
    into the skill's directory, where `btc check` and `btc synth` look them up.  A skill
    whose weights were trained for its declaration as it is now is skipped (--force
    retrains it).

    \b
    Examples:
      btc skills cheetah.bt
      btc skills cheetah.bt -o skills/ --skill forward --force
    """
    import btc

    command = shlex.join(
        ["btc", "skills", file, *(["-o", out] if out else []), *[a for n in names for a in ("--skill", n)], *(["--force"] if force else [])]
    )

    def start(spec):
        click.echo(f"skill {spec.name}: training budget {spec.steps:,} environment steps on {spec.env_id}", err=True)

    def progress(name, steps, mean):
        said = "no episode ended" if mean is None else f"mean return {mean:.2f}"
        click.echo(f"  {name}: {steps:,} steps, {said}", err=True)

    for result in btc.train_skills(file, out, names=list(names), force=force, progress=progress, on_start=start, command=command):
        s = result.score
        score = f"score {s['mean']:.2f} ± {s['std']:.2f} over {s['episodes']} episodes (environment's return {s['env_mean']:.2f} ± {s['env_std']:.2f})"
        if result.cached:
            click.echo(f"skill {result.name}: up to date ({result.manifest_path}), {result.steps:,} steps, {score}; --force retrains it")
        else:
            took = result.manifest["training"]["seconds"]
            click.echo(f"skill {result.name}: {result.steps:,} steps in {took:.1f} s, {score} -> {result.weights}, {result.manifest_path}")


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--seeds", required=True, metavar="SEEDS", help="Seeds to run: 0-9, 0,3,5 or 0-2,7.")
@out_option
@click.option("--force", is_flag=True, help="Write into a non-empty output directory.")
@click.option(
    "--set",
    "sets",
    multiple=True,
    callback=_set_option,
    metavar="KEY=V1,V2",
    help="A synth setting, repeatable: one value fixes it, several are swept (every combination is a trial).",
)
@click.option("--workers", default=None, type=click.IntRange(min=1), help="Trials at a time on the local pool (default: the cores).")
@click.option(
    "--ray",
    "ray_address",
    is_flag=False,
    flag_value="local",
    default=None,
    metavar="[ADDRESS]",
    help="Run the trials as Ray Tune trials, one CPU each: on a local Ray, or the cluster at ADDRESS (pip install 'btc[ray]').",
)
@click.option(
    "--validation-episodes",
    default=100,
    show_default=True,
    type=click.IntRange(min=1),
    help="Episodes (from seed 10,000,000) that choose the best tree.",
)
@reports_errors
def sweep(file, seeds, out, force, sets, workers, ray_address, validation_episodes):
    """Synthesize FILE's tree for every seed and every combination of the swept settings,
    each trial in a process of its own (or a Ray Tune trial with --ray), and gather them in
    DIR: one folder per trial (what `btc synth -o` writes), summary.csv (a row per trial,
    rewritten as each ends) and best.bt, the tree that did best on validation episodes —
    never on the final ones.  Prints a line per trial as it ends and a table at the end:
    the final score's mean ± std over seeds per setting.  Exit status 1 when a trial
    failed, 130 on Ctrl-C (the finished trials are kept).

    \b
    Examples:
      btc sweep examples/cartpole.bt --seeds 0-7 -o sweep/
      btc sweep examples/acrobot.bt --seeds 0-2 --set lr=0.01,0.003 --set search=50000 -o sweep/
      btc sweep examples/cartpole.bt --seeds 0-9 --ray -o sweep/
      btc sweep examples/cartpole.bt --seeds 0-99 --ray 10.0.0.5:6379 -o sweep/
    """
    import math

    import btc
    from btc._sweep import parse_seeds

    program = btc.load(file)
    fixed, grid = {}, {}
    for key, text in sets.items():
        values = [_setting_values({key: part})[key] for part in text.split(",")]
        twice = next((v for i, v in enumerate(values) if v in values[:i]), None)
        if twice is not None:
            raise click.BadParameter(f"{key}={text} names {twice} twice: each value is a trial of every seed", param_hint="'--set'")
        if len(values) == 1:
            fixed[key] = values[0]
        else:
            grid[key] = values
    try:
        seed_list = parse_seeds(seeds)
    except btc.CompileError as e:
        raise click.BadParameter(e.message, param_hint="'--seeds'") from None
    btc._api.check_output_dir(out, force, "--force")
    total = len(seed_list) * math.prod(len(v) for v in grid.values())
    done = [0]

    def ended(trial, result):
        done[0] += 1
        if trial.score is not None:
            s, v = trial.score, trial.validation
            how = f"{s['mean']:.2f} ± {s['std']:.2f}" + (f", validation {v['mean']:.2f}" if v else "")
        else:
            how = "not scored"
        note = "" if trial.status == "ok" else f" — {trial.status}"
        click.echo(f"trial {trial.index} ({trial.label}): {how}, {trial.seconds:.0f}s{note} [{done[0]}/{total} done]", err=True)

    with sigterm_as_interrupt() as got:  # SIGTERM stops the trials as Ctrl-C does, the summary written
        result = btc.sweep(
            program,
            seed_list,
            out,
            grid=grid,
            workers=workers,
            ray=ray_address,
            validation_episodes=validation_episodes,
            on_trial=ended,
            force=force,
            **fixed,
        )
    click.echo(btc.sweep_table(result))
    click.echo(f"{len(result.trials)} trials in {result.seconds:.0f}s; wrote {os.path.join(out, 'summary.csv')}")
    if result.interrupted:
        sys.exit(EXIT_SIGTERM if got.get("signal") == signal.SIGTERM else EXIT_SIGINT)
    if any(t.status != "ok" for t in result.trials):
        sys.exit(EXIT_USER)


@main.command("eval")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--episodes", "-n", default=100, show_default=True, type=click.IntRange(min=1), help="Episodes to run.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Episode i starts from reset(seed = SEED + i).")
@click.option(
    "--env",
    "env_id",
    default=None,
    help="Another environment to run the tree in (generalisation): a gymnasium id (module:EnvId imports the module first) "
    "or the language's env expression, e.g. 'gym(\"MiniGrid-Empty-5x5-v0\", size = 16)'.",
)
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON object: the score, env id, seed, every episode's return and the reports."
)
@click.option(
    "--video", "video_dir", default=None, type=click.Path(file_okay=False), help="Record the episodes as MP4 videos in this directory."
)
@reports_errors
def eval_(file, episodes, seed, env_id, tree_name, as_json, video_dir):
    """Run FILE's tree in its environment and score it: mean ± std of the return over
    the episodes, the mean episode length, the success rate where the task defines
    success, and the mean ± std of each of its reports.  Scores come from the discrete
    tree, ticked by the interpreter.

    \b
    Examples:
      btc eval examples/cartpole_hand.bt
      btc eval examples/cartpole_hand.bt --episodes 1000 --json
      btc eval examples/cartpole_hand.bt --env CartPole-v0 --seed 7
      btc eval examples/cartpole_hand.bt --episodes 3 --video videos/
    """
    import btc

    program = _load(file)
    tree = _tree(program, tree_name)
    from ._task_check import check_env_override
    from ._warnings import step_limit_warning

    if env_id is not None:  # made and checked once, here: the warning below reads its step limit
        program = dataclasses.replace(program, task=check_env_override(program.task, env_id))
    if program.task.step_limit is None:  # the episodes may never end: say so before they start
        span, where = (None, "--env") if env_id else (program.env_span, program.path)
        _warn([step_limit_warning(program.task, span, where)])
    from ._report import EpisodeProgress

    shown = EpisodeProgress(episodes)
    try:
        score = btc.evaluate(program, episodes=episodes, seed=seed, tree=tree_name, video=video_dir, progress=shown)
    finally:
        shown.close()
    if as_json:
        click.echo(json.dumps(_finite_json(score.as_dict()), allow_nan=False))
        return
    env = env_id or program.task.env_id
    line = f"{tree.name} on {env}: {score.mean:.2f} ± {score.std:.2f} over {episodes} episodes, mean length {score.mean_length:.1f}"
    if score.success_rate is not None:
        line += f", success rate {100 * score.success_rate:.1f}%"
    if score.metrics:
        line += "; " + score.metrics_text()
    click.echo(line)


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["text", "dot", "svg"]),
    default="text",
    show_default=True,
    help="text, Graphviz source, or SVG (needs graphviz's dot).",
)
@reports_errors
def show(file, tree_name, fmt):
    """Print FILE's tree for people: conditions and actions as formulas over the
    inputs' names, actions by name where the task declares them.

    \b
    Examples:
      btc show examples/cartpole_hand.bt
      btc show examples/cartpole_hand.bt --format svg > tree.svg
    """
    import btc

    program = _load(file)
    if fmt == "text":
        click.echo(btc.show(program, tree_name), nl=False)
        return
    from .backends.dot import dot_text, svg

    source = dot_text(program.task, _tree(program, tree_name))
    click.echo(source if fmt == "dot" else svg(source), nl=False)


def _targets():
    from .backends import TARGETS

    return list(TARGETS)


@main.command("export")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--target", "-t", required=True, type=click.Choice(_targets()), help="What to generate (see docs/export.md).")
@click.option(
    "-o",
    "out",
    default=None,
    help="Output directory (or file, for the one-file targets python and dot); default (or -): stdout for one file, else the current directory.",
)
@click.option("--force", is_flag=True, help="Overwrite files that exist.")
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option("--name", default=None, help="Name of the generated files and identifiers (default: the tree's name).")
@reports_errors
def export_(file, target, out, force, tree_name, name):
    """Generate code for FILE's tree: a standalone Python module, C99 (header and
    source), BehaviorTree.CPP v4 XML with a C++ node header, or Graphviz source.
    docs/export.md describes each target's API.  Existing files are not overwritten
    without --force.

    \b
    Examples:
      btc export examples/cartpole_hand.bt --target python -o cartpole_policy.py
      btc export examples/cartpole_hand.bt --target c -o build/
    """
    import btc
    from btc._api import export_files

    program = _load(file)
    if out is None or out == "-":  # "-o -": standard output, as for the one-file targets by default
        files = btc.export(program, target, name=name, tree=tree_name)
        if len(files) == 1:
            click.echo(next(iter(files.values())), nl=False)
            return
        if out == "-":
            raise click.BadParameter(
                f"'-' (standard output) takes one file, and --target {target} writes {len(files)} ({', '.join(files)}): give a directory",
                param_hint="'-o'",
            )
        out = "."
    files = export_files(program, target, out, name=name, tree=tree_name, force=force, words=("--force", "-o"))
    for path in files.paths:
        click.echo(f"wrote {path}")
