"""The ``btc`` command line.

Exit status: 0 success, 1 a mistake in the user's input (reported as
``file:line:col: error: …``), 2 a usage error (click's), 3 an internal error of btc.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import traceback

import click

from ._source import CompileError

EXIT_USER = 1
EXIT_INTERNAL = 3


def fail(message: str) -> None:
    raise CompileError(None, message)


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
        except KeyboardInterrupt:
            click.echo("btc: interrupted", err=True)
            sys.exit(130)
        except (click.exceptions.Exit, click.ClickException, SystemExit):
            raise
        except Exception as e:  # a bug in btc: say so, briefly
            if os.environ.get("BTC_DEBUG"):
                traceback.print_exc()
            click.echo(f"btc: internal error: {type(e).__name__}: {e} (set BTC_DEBUG=1 for the traceback)", err=True)
            sys.exit(EXIT_INTERNAL)

    return wrapper


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="btc", prog_name="btc")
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


def _load(path: str):
    from . import load

    return load(path)


def _tree(program, name: str | None):
    if not program.trees:
        fail(f"{program.path} has no tree block: write one, or run `btc synth {program.path} -o DIR` to make one")
    if name is None:
        return program.trees[0]
    for tree in program.trees:
        if tree.name == name:
            return tree
    fail(f"{program.path} has no tree '{name}'; it has " + ", ".join(t.name for t in program.trees))


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@reports_errors
def check(file):
    """Check FILE and describe it: the task, its inputs, the grammar, and the size of
    the derivation graph at the depth bound.

    \b
    Example:
      btc check examples/cartpole.bt
    """
    from . import lower
    from ._describe import describe_program

    program = _load(file)
    graph = lower(program.grammar, program.synth["depth"]) if program.grammar else None
    click.echo(describe_program(program, graph))


def _extract_option(ctx, param, value):
    if value is None:
        return None
    from ._settings import parse_extract_option

    try:
        return parse_extract_option(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "out", required=True, type=click.Path(file_okay=False), help="Output directory.")
@click.option("--seed", default=None, type=click.IntRange(min=0), help="Random seed (default: the synth block's).")
@click.option("--steps", default=None, type=click.IntRange(min=0), help="Environment steps of search (default: the synth block's).")
@click.option("--finetune", default=None, type=click.IntRange(min=0), help="Environment steps of fine-tuning; 0 skips it.")
@click.option("--polish", default=None, type=click.IntRange(min=0), help="Environment steps of polishing; 0 skips it.")
@click.option("--depth", default=None, type=click.IntRange(min=1), help="Derivation-graph depth bound (default: the synth block's).")
@click.option(
    "--extract", default=None, callback=_extract_option, metavar="METHOD",
    help="greedy, fallback, or fallback:THRESHOLD[:ascending|descending] (default: the synth block's).",
)
@click.option("--episodes", default=None, type=click.IntRange(min=1), help="Episodes of the final hard-tree evaluation (default 1000).")
@reports_errors
def synth(file, out, seed, steps, finetune, polish, depth, extract, episodes):
    """Synthesize a behavior tree for FILE's task from its grammar: search the derivation
    graph with PPO (architecture weights and node parameters), extract a discrete tree
    (the paper's Algorithm 1, or greedy), fine-tune its parameters while the gates anneal
    to the hard semantics, polish them with the cross-entropy method scored by the hard
    tree itself, drop the nodes that never run, and score the hard tree.

    Writes DIR/<task>.bt (the task and the tree: `btc eval`, `btc show` and `btc export`
    read it), DIR/extracted.bt (the tree before fine-tuning), the trained graph
    (graph.pt), metrics.csv and learning_curve.png for every stage, and the likeliest
    productions per position (architectures.txt).  Ctrl-C ends the running stage and
    writes the best tree so far (exit status 130).  The same file and seed give the same
    tree, byte for byte.

    \b
    Examples:
      btc synth examples/cartpole.bt -o out
      btc synth examples/pendulum.bt -o out --seed 1 --extract fallback:0.2
      btc synth examples/mountaincar.bt -o out --polish 200000
      btc eval out/cartpole.bt --episodes 1000
    """
    from ._synth import run_synth

    text, interrupted = run_synth(file, out, seed, steps, depth, extract, finetune, episodes, polish)
    click.echo(text)
    if interrupted:
        sys.exit(130)


@main.command("eval")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--episodes", "-n", default=100, show_default=True, type=click.IntRange(min=1), help="Episodes to run.")
@click.option("--seed", default=0, show_default=True, type=int, help="Episode i starts from reset(seed = SEED + i).")
@click.option("--env", "env_id", default=None, help="Another gymnasium id to run the tree in (generalisation).")
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@reports_errors
def eval_(file, episodes, seed, env_id, tree_name, as_json):
    """Run FILE's tree in its environment and score it: mean ± std of the return over
    the episodes, the mean episode length, and the success rate where the task defines
    success.  Scores come from the discrete tree, ticked by the interpreter.

    \b
    Examples:
      btc eval examples/cartpole_hand.bt
      btc eval out/cartpole.bt --episodes 1000 --json
      btc eval examples/mountaincar.bt --env MountainCar-v0 --seed 7
    """
    from btc.runtime.evaluate import run_episodes
    from btc.runtime.tick import TreePolicy

    from ._check import check_env_override

    program = _load(file)
    tree = _tree(program, tree_name)
    if env_id is not None:
        check_env_override(program.task, env_id)
    score = run_episodes(TreePolicy(program.task, tree.root), program.task, episodes, seed, env_id)
    if as_json:
        click.echo(json.dumps(score.as_dict()))
        return
    env = env_id or program.task.env_id
    line = f"{tree.name} on {env}: {score.mean:.2f} ± {score.std:.2f} over {episodes} episodes, mean length {score.mean_length:.1f}"
    if score.success_rate is not None:
        line += f", success rate {100 * score.success_rate:.1f}%"
    click.echo(line)


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option("--format", "fmt", type=click.Choice(["text", "dot", "svg"]), default="text", show_default=True,
              help="text, Graphviz source, or SVG (needs graphviz's dot).")
@reports_errors
def show(file, tree_name, fmt):
    """Print FILE's tree for people: conditions as formulas over the inputs' names,
    actions by name where the task declares them.

    \b
    Example:
      btc show examples/cartpole_hand.bt
      btc show examples/cartpole_hand.bt --format svg > tree.svg
    """
    from .backends._cli import show_formatted

    program = _load(file)
    click.echo(show_formatted(program, _tree(program, tree_name), fmt), nl=False)


@main.command("export")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--target", "-t", required=True, type=click.Choice(["python", "c", "btcpp", "dot"]), help="What to generate.")
@click.option("-o", "out", default=None, help="Output directory (or file, for python and dot); default: stdout for one file, else the current directory.")
@click.option("--tree", "tree_name", default=None, help="Which tree of the file (default: the first).")
@click.option("--name", default=None, help="Name of the generated files and identifiers (default: the tree's name).")
@reports_errors
def export_(file, target, out, tree_name, name):
    """Generate code for FILE's tree: a standalone Python module, C99 (header and
    source), BehaviorTree.CPP v4 XML with a C++ node header, or Graphviz source.
    docs/export.md describes each target's API.

    \b
    Examples:
      btc export examples/cartpole_hand.bt --target python -o cartpole_policy.py
      btc export examples/cartpole_hand.bt --target c -o build/
    """
    from .backends._cli import write_export

    program = _load(file)
    for text in write_export(program, _tree(program, tree_name), target, out, name):
        click.echo(text, nl=False)
