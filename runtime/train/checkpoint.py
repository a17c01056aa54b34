"""Checkpoints: a synthesis saved as it goes, so that a killed run resumes and ends with
the same tree, byte for byte, as a run that never stopped.

One file, replaced atomically (a temporary file renamed over it), holds what the run is —
the source's sha256, btc's version, the settings — and what it has done: the search's
trainer state every ``checkpoint_every`` updates, the search's result once it has ended,
then fine-tuning's trainer state and selection likewise, and its result.  Everything in
it is tensors and plain values, read back with ``torch.load(weights_only=True)``.
Extraction, polishing and the final evaluation are not saved: each is determined by its
input and the seed, so a resumed run does them again.
"""

from __future__ import annotations

import dataclasses
import os

import torch

from ..evaluate import Score

FORMAT = 1


class CheckpointError(Exception):
    """A checkpoint that cannot be resumed; ``str()`` says why and what to do."""


class Checkpoint:
    """``saved`` maps a stage's key ("search", "searched", "finetune") to its state."""

    def __init__(self, path: str, identity: dict, every: int, saved: dict | None = None):
        self.path, self.identity, self.every = path, identity, every
        self.saved: dict = {} if saved is None else saved

    def due(self, update: int) -> bool:
        return self.every > 0 and update % self.every == 0

    def save(self, key: str, state: dict, drop: tuple = ()) -> None:
        self.saved[key] = state
        for old in drop:
            self.saved.pop(old, None)
        directory = os.path.dirname(self.path) or "."
        os.makedirs(directory, exist_ok=True)
        tmp = os.path.join(directory, f".{os.path.basename(self.path)}.tmp")
        try:
            torch.save({"identity": self.identity, "saved": self.saved}, tmp)
            os.replace(tmp, self.path)
        except BaseException:  # Ctrl-C or SIGTERM mid-write: the last whole checkpoint stays, no partial file
            if os.path.exists(tmp):
                os.remove(tmp)
            raise

    def remove(self) -> None:
        if os.path.exists(self.path):
            os.remove(self.path)

    @staticmethod
    def is_one(path: str) -> bool:
        """Whether the file at ``path`` is a btc checkpoint (of any run): what a new run may
        write over."""
        try:
            return isinstance(torch.load(path, weights_only=True).get("identity"), dict)
        except Exception:  # not one of ours, whatever torch raised
            return False

    @classmethod
    def load(cls, path: str, identity: dict, every: int) -> Checkpoint:
        """The checkpoint at ``path``, which must have been written by a run of the same
        source, settings and btc version."""
        if not os.path.exists(path):
            raise CheckpointError(
                f"there is no checkpoint to resume at {path}: a run writes one every checkpoint_every updates and removes it when it ends"
            )
        try:
            data = torch.load(path, weights_only=True)
            theirs = data["identity"]
        except Exception as e:  # a file that is not one of ours: say so, whatever torch raised
            raise CheckpointError(f"{path} is not a btc checkpoint ({type(e).__name__}): remove it and start the run again") from None
        if theirs.get("format") != FORMAT or theirs.get("btc") != identity["btc"]:
            raise CheckpointError(
                f"{path} was written by btc {theirs.get('btc')}, this is btc {identity['btc']}: resume it with that version, or start again"
            )
        if theirs.get("task", identity["task"]) != identity["task"]:  # checkpoints before 2026-12-23 name none
            raise CheckpointError(
                f"{path} was written by a run of task {theirs['task']}, not {identity['task']}:"
                " resume that task's file, or write this run to another folder"
            )
        if theirs.get("source") != identity["source"]:
            raise CheckpointError(
                f"{path} was written for another version of the input file: resume with the file as it was, or start again"
            )
        changed = [
            f"{k} = {theirs['settings'].get(k)} there, {v} here" for k, v in identity["settings"].items() if theirs["settings"].get(k) != v
        ]
        if changed:
            raise CheckpointError(f"{path} was written with other settings ({'; '.join(changed)}): resume with the run's own settings")
        return cls(path, identity, every, data["saved"])


def identity(source_sha256: str, config, version: str, task: str) -> dict:
    """What a checkpoint must match to be resumed: the source, every setting that can
    change the tree; the task's name only says which run a refused checkpoint was."""
    settings = {k: str(v) for k, v in config.as_dict().items() if k != "checkpoint_every"}
    return {"format": FORMAT, "btc": version, "source": source_sha256, "settings": settings, "task": task}


def score_state(score: Score) -> dict:
    return dataclasses.asdict(score)


def score_of(state: dict) -> Score:
    return Score(**state)
