"""What ``btc synth`` prints: a progress line while it trains and a summary at the end."""

from __future__ import annotations

import math
import os
import sys
import time


def number(value, fmt: str = "8.2f") -> str:
    """A value for the progress line: "—" before there is one (no episode finished yet)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—".rjust(int(fmt.split(".")[0] or 0))
    return format(value, fmt)


QUIET_FINAL = 10.0  # seconds: off a terminal, a final evaluation shorter than this prints no progress


class ProgressLine:
    """A one-line progress display on stderr: stage, steps (the final evaluation:
    episodes), mean return, ω entropy or the gate temperature, time.  On a terminal it
    redraws one line; elsewhere it prints a line per tenth of each stage (of the final
    evaluation, only once it has run :data:`QUIET_FINAL` seconds)."""

    def __init__(self, config, stream=None):
        self.totals = {"search": config.search, "finetune": config.finetune, "polish": config.polish}
        self.stream = stream or sys.stderr
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.stage: str | None = None
        self.tenth = -1

    def __call__(self, stage: str, row: dict) -> None:
        if stage != self.stage:
            if self.stage is not None and self.live:
                self.stream.write("\n")
            self.stage, self.tenth = stage, -1
        final, fit = stage == "final", stage == "fit"  # fit: the tabular search's, in Adam steps
        done, total = (row["episodes"] if final else row["step"]), (row["of"] if final or fit else self.totals[stage])
        frac = min(done / max(total, 1), 1.0)
        if not self.live and (int(10 * frac) == self.tenth or (final and row["seconds"] < QUIET_FINAL)):
            return
        self.tenth = int(10 * frac)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        if fit:
            from btc.runtime.train.tabular import share_text

            best = "—" if row["agreement"] is None else share_text(row["agreement"])
            middle = f"Adam steps  fit {row['fit']}, best agreement {best}"
        else:
            if final:
                extra = f"{row['step']:,} steps"
            elif stage == "search":
                extra = f"ω entropy {row['arch_entropy']:.3f}"
            elif stage == "finetune":
                extra = f"temperature {row['temperature']:.3f}"
            else:
                extra = f"best {number(row['best_return'], '.2f')}"
            middle = f"{'episodes' if final else 'steps'}  mean return {number(row['mean_return'])}  {extra}"
        text = f"{stage:>8} [{bar}] {done:>8,}/{total:,} {middle}  {row['seconds']:5.0f}s"
        self.stream.write("\r" + text if self.live else text + "\n")
        self.stream.flush()

    def stage_ended(self, report) -> None:
        """A stage's score as it ends, on a line of its own."""
        if self.stage is not None and self.live:
            self.stream.write("\n")
        self.stage = None
        self.stream.write(report.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.stage is not None and self.live:
            self.stream.write("\n")
            self.stream.flush()


class EpisodeProgress:
    """``btc eval``'s progress on a terminal (elsewhere nothing): episodes ended, their mean
    return, time, redrawn at most every :data:`REDRAW` seconds and erased at the end, so
    that the score's line stands alone."""

    def __init__(self, episodes: int, stream=None):
        self.episodes, self.stream = episodes, stream or sys.stderr
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.began = self.drawn = time.time()
        self.width = 0

    def __call__(self, returns: list, steps: int) -> None:
        now = time.time()
        if not self.live or now - self.drawn < REDRAW:
            return
        self.drawn = now
        frac = min(len(returns) / max(self.episodes, 1), 1.0)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        text = f"    eval [{bar}] {len(returns):>8,}/{self.episodes:,} episodes  mean return {sum(returns) / len(returns):8.2f}  {steps:,} steps  {now - self.began:5.0f}s"
        self.width = max(self.width, len(text))
        self.stream.write("\r" + text)
        self.stream.flush()

    def close(self) -> None:
        if self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()


REDRAW = 0.2  # seconds between two redraws of btc eval's progress line


def summary_text(synthesis, paths: list, resume: str | None = None) -> str:
    """What a run did, for people; ``resume``: the command that resumes an interrupted
    run from its checkpoint."""
    from btc.runtime.tree import count_nodes, count_params

    run = synthesis.run
    root = run.tree.root
    lines = []
    if run.interrupted:
        from ._outputs import interrupted_stage

        if run.failure is not None:
            lines.append(f"stopped during {run.failure.stage}: kept the best tree found so far")
        else:
            lines.append(f"interrupted during {interrupted_stage(run)}: kept the best tree found so far")
    lines.append(
        f"trained {run.env_steps:,} environment steps in {run.seconds:.0f}s "
        f"(search {run.search.env_steps:,}, extraction {run.extraction.env_steps if run.extraction else 0:,}, "
        f"fine-tuning {run.finetuned.env_steps if run.finetuned else 0:,}, "
        f"polishing {run.polished.env_steps if run.polished else 0:,})"
    )
    if run.pruned is not None:
        lines += run.pruned.lines()
    if run.score is not None:
        s = run.score
        lines.append(
            f"hard tree: {s.mean:.2f} ± {s.std:.2f} over {s.episodes} episodes; {count_nodes(root)} nodes, {count_params(root)} parameters"
        )
    else:
        how = "stopped" if run.failure is not None else "interrupted"
        lines.append(f"hard tree: not scored ({how} before the final evaluation)")
    lines.append("wrote " + ", ".join(paths))
    if run.interrupted:
        tree = next((p for p in paths if p.endswith(f"{synthesis.program.task.name}.bt")), f"{synthesis.program.task.name}.bt")
        if run.score is None and run.failure is None:  # after a failure, scoring the tree would meet it again
            lines.append(f"to score the tree: btc eval {tree} --episodes {run.config.eval_episodes}")
        resumable = resume is not None and synthesis.checkpoint is not None and os.path.exists(synthesis.checkpoint)
        if resumable and run.failure is None:  # after a failure the error says what to fix; resuming would meet it again
            lines.append(f"to go on from the last checkpoint: {resume}")
        elif run.failure is None:
            lines.append("to start over: the same command with --force (the same seed gives the same run)")
    return "\n".join(lines)
