"""What a synthesis leaves on disk: the tree as .bt text (with a header that reproduces
the run), the tree before fine-tuning, the trained graph, the metrics of every stage, the
learning curve and the likeliest architectures.  Each file is written to a temporary
name and renamed, so a run killed mid-write leaves no truncated file."""

from __future__ import annotations

import csv
import hashlib
import io
import os

from ._print import program_text
from ._source import CompileError


def btc_version() -> str:
    """The running code's version: btc.__version__ (pyproject.toml reads it), not the
    installed metadata, which an editable install leaves stale after a version bump."""
    from btc import __version__

    return __version__


FIXED_NAMES = ("graph.pt", "metrics.csv", "learning_curve.png", "architectures.txt", "extracted.bt")


def check_outputs_writable(out_dir: str, program, also: tuple = ()) -> None:
    """Refuse a directory where a run of ``program`` writes one of its files to ``out_dir``
    (or one of ``also``): the run could not write it at the end."""
    for name in (*FIXED_NAMES, f"{program.task.name}.bt", *also):
        path = os.path.join(out_dir, name)
        if os.path.isdir(path):
            raise CompileError(None, f"{path} is a directory, where btc synth writes a file: move it, or choose another -o")


def write_outputs(out_dir: str, synthesis, command: str | None = None) -> list:
    """Every output file in ``out_dir``; returns the paths written."""
    import torch

    program, run = synthesis.program, synthesis.run
    os.makedirs(out_dir, exist_ok=True)
    paths: list = []

    def put(name: str, data: bytes) -> None:
        path = os.path.join(out_dir, name)
        tmp = os.path.join(out_dir, f".{name}.tmp")
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
        paths.append(path)

    buffer = io.BytesIO()
    torch.save(run.search.model.state_dict(), buffer)
    put("graph.pt", buffer.getvalue())
    rows = metrics_rows(run)
    text = io.StringIO(newline="")
    fields = list(dict.fromkeys(k for row in rows for k in row))
    writer = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    put("metrics.csv", text.getvalue().encode())
    put("learning_curve.png", learning_curve_png(synthesis, rows))
    put("architectures.txt", architectures_text(run.search).encode())
    header = run_header(synthesis, command)
    how = f"# The tree extracted by {run.config.extract} after {run.search.env_steps} steps of search"
    fit = run.extraction.distilled if run.extraction is not None else None
    if fit is not None and fit.kept:
        how += f", its parameters distilled to the search's policy ({fit.fit})"
    config = run.config
    after = " before fine-tuning" if config.finetune > 0 else " before polishing" if config.polish > 0 else ""
    extracted = header + [how + f",{after}." if after else how + "."]
    put("extracted.bt", program_text(program.task_text, program.user_node_texts(), run.extracted, header="\n".join(extracted)).encode())
    name = f"{program.task.name}.bt"
    final = program_text(program.task_text, program.user_node_texts(), run.tree, header="\n".join(header + summary_lines(run, name)))
    put(name, final.encode())
    paths += copy_skills(program, out_dir)
    return paths


def copy_skills(program, out_dir: str) -> list:
    """The trained skills a program declares, copied where the written files read them:
    those files hold the skill blocks as written, so a relative ``dir`` is resolved
    against ``out_dir`` (an absolute one already names the weights)."""
    import shutil

    paths = []
    for name, spec in program.skills.items():
        written = program.skill_dirs[name]
        if os.path.isabs(written):
            continue
        target = os.path.join(out_dir, written)
        os.makedirs(target, exist_ok=True)
        for source in (spec.weights_path, spec.manifest_path):
            if os.path.exists(source) and os.path.abspath(os.path.dirname(source)) != os.path.abspath(target):
                paths.append(shutil.copy2(source, os.path.join(target, os.path.basename(source))))
    return paths


def file_sha256(path: str) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def run_header(synthesis, command: str | None) -> list:
    """What reproduces the run: the command, the seed, depth and budgets with every other
    setting that differs from the defaults, btc's version and the input's sha256."""
    program, config = synthesis.program, synthesis.run.config
    name = os.path.basename(program.path)
    lines = [f"# Synthesized by `{command or f'btc synth {name}'}` with btc {btc_version()}."]
    digest = file_sha256(program.path) if os.path.exists(program.path) else hashlib.sha256(program.source.text.encode()).hexdigest()
    lines.append(f"# Input {name}, sha256 {digest}.")
    settings = ", ".join(f"{k} = {v}" for k, v in config.as_dict().items() if k in _SHOWN or k in config.overrides())
    lines.append(f"# Settings: {settings}.")
    return lines


_SHOWN = ("seed", "depth", "search", "finetune", "polish")  # always in the header, default or not


def summary_lines(run, name: str = "TREE.bt") -> list:
    """The tree's header after the run's: its training, its score, what pruning dropped,
    and, for an interrupted run, that the tree is the best so far and not scored
    (``name``: the file the header heads, for the command that scores it)."""
    lines = [f"# {run.env_steps} environment steps of training."]
    if run.score is not None:
        s = run.score
        lines.append(f"# Hard tree over {s.episodes} episodes (btc eval --episodes {s.episodes}): {s.mean:.2f} ± {s.std:.2f}.")
    if run.pruned is not None and run.pruned.dropped:
        lines += ["# " + line for line in run.pruned.lines()]
    if run.failure is not None:
        lines.append(f"# Stopped: {run.failure.message()}. This is the best tree found before it.")
    elif run.interrupted:
        lines.append(f"# Interrupted during {interrupted_stage(run)}: this is the best tree found before the stop.")
        if run.score is None:
            episodes = run.config.eval_episodes
            lines.append(f"# NOT SCORED: the run stopped before the final evaluation; `btc eval {name} --episodes {episodes}` scores it.")
    return lines


def interrupted_stage(run) -> str:
    """The stage an interrupt (Ctrl-C, SIGTERM) ended, for people."""
    if run.search.interrupted:
        return "the search"
    if run.finetuned is not None and run.finetuned.interrupted:
        return "fine-tuning"
    if run.polished is not None and run.polished.interrupted:
        return "polishing"
    return "the final evaluation"


def architectures_text(result, top: int = 3) -> str:
    """The ``top`` most likely productions at every position that has a choice."""
    probs = result.model.choice_probs()
    lines = ["# position (nonterminal, level, parent): probability production, most likely first"]
    for pos in result.graph.positions:
        if pos.index not in probs:
            continue
        p = probs[pos.index]
        order = sorted(range(len(p)), key=lambda i: -p[i])[:top]
        parent = "root" if pos.parent is None else f"parent {pos.parent}"
        choices = "  |  ".join(f"{p[i]:.3f} {pos.productions[i].label}" for i in order)
        lines.append(f"{pos.index:4d} ({pos.nonterminal}, level {pos.level}, {parent}):  {choices}")
    return "\n".join(lines) + "\n"


def metrics_rows(run) -> list:
    """One row per PPO update of both training stages and per polishing generation, with
    a ``stage`` column and the environment steps counted across stages."""
    rows = [{"stage": "search", **scalars(row)} for row in run.search.history]
    offset = run.search.env_steps + (run.extraction.env_steps if run.extraction is not None else 0)
    for name, stage in (("finetune", run.finetuned), ("polish", run.polished)):
        if stage is not None:
            rows += [{"stage": name, **scalars(row), "step": row["step"] + offset} for row in stage.history]
            offset += stage.env_steps
    return rows


def scalars(row: dict) -> dict:
    """A progress row without its per-episode lists (``finished``): one CSV cell a column."""
    return {k: v for k, v in row.items() if not isinstance(v, (tuple, list))}


STAGE_COLOURS = {"search": "tab:blue", "extract": "tab:grey", "finetune": "tab:green", "polish": "tab:purple"}
STAGE_LABELS = {"search": "search", "extract": "extract", "finetune": "fine-tune", "polish": "polish"}


def learning_curve_png(synthesis, rows: list) -> bytes:
    """Each stage as a labelled band, the soft policy's and the hard trees' returns, ω's
    entropy, the final score, and the stage the kept tree came from."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = synthesis.run
    fig, ax = plt.subplots(figsize=(7, 3.8), dpi=120)
    bands = stage_bands(run)
    for stage, (lo, hi) in bands.items():
        ax.axvspan(lo, hi, color=STAGE_COLOURS[stage], alpha=0.07, lw=0)
        ax.text((lo + hi) / 2, 1.0, STAGE_LABELS[stage], transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7)
    search = [r for r in rows if r["stage"] == "search"]
    tune = [r for r in rows if r["stage"] == "finetune"]
    polish = [r for r in rows if r["stage"] == "polish"]
    ax.plot([r["step"] for r in search], [r["mean_return"] for r in search], color="tab:blue", label="search (soft policy)")
    if tune:
        ax.plot([r["step"] for r in tune], [r["mean_return"] for r in tune], color="tab:green", label="fine-tune (soft policy)")
        hard = [r for r in tune if r.get("hard_mean") is not None]
        ax.plot([r["step"] for r in hard], [r["hard_mean"] for r in hard], "o", ms=3, color="black", label="fine-tune (hard tree)")
    if polish:
        one = len(polish) == 1  # a single generation draws no line: mark its point
        ax.plot(
            [r["step"] for r in polish],
            [r["mean_return"] for r in polish],
            "o-" if one else "-",
            ms=3,
            color="tab:purple",
            label="polish (hard trees, mean)",
        )
        ax.plot(
            [r["step"] for r in polish], [r["best_return"] for r in polish], "^", ms=3, color="tab:purple", label="polish (best hard tree)"
        )
    if run.score is not None:
        ax.axhline(run.score.mean, color="black", lw=0.8, ls=":")
        ax.annotate(
            f"final hard tree {run.score.mean:.2f} ± {run.score.std:.2f} (kept from {kept_from(run)})",
            xy=(0.01, run.score.mean),
            xycoords=("axes fraction", "data"),
            fontsize=7,
            va="bottom",
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean return")
    ax.legend(loc="lower right", fontsize=7)
    ax2 = ax.twinx()
    ax2.plot([r["step"] for r in search], [r["arch_entropy"] for r in search], color="tab:orange", lw=0.8)
    ax2.set_ylabel("ω entropy (nats)", color="tab:orange")
    ax.set_title(f"btc synth: {run.task.name}", pad=14)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png", metadata={"Software": None})
    plt.close(fig)
    return out.getvalue()


def stage_bands(run) -> dict:
    """{stage: (first step, last step)} on the metrics' step axis."""
    bands, offset = {}, 0
    for name, stage in (("search", run.search), ("extract", run.extraction), ("finetune", run.finetuned), ("polish", run.polished)):
        if stage is not None and stage.env_steps > 0:
            bands[name] = (offset, offset + stage.env_steps)
            offset += stage.env_steps
    return bands


def kept_from(run) -> str:
    """Which stage's tree the final one is."""
    before_polish = run.finetuned.root if run.finetuned is not None else run.extracted.root
    if run.polished is not None and run.polished.root is not before_polish:
        return "polishing"
    if run.finetuned is not None and run.finetuned.root is not run.extracted.root:
        return "fine-tuning"
    return "extraction"
