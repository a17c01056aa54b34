"""``btc.train_skills``: train the skills a .bt file declares and write their weights
(``NAME.pt``, a state dict) and manifests (``NAME.json``) where the file reads them.

A skill whose manifest records its declaration as it is now, with the weights file it
describes, is up to date and not retrained (unless ``force``): the manifest holds the
declaration's sha256, so editing the reward, the policy, the budget or the environment
makes it stale."""

from __future__ import annotations

import dataclasses
import json
import os
import platform
from collections.abc import Callable
from dataclasses import dataclass

from btc._api import check_output_dir
from btc.compiler import CompileError
from btc.compiler._check import load_skills
from btc.runtime.skills import FORMAT, SkillError, SkillSpec, file_sha256, read_manifest


@dataclass
class TrainedSkill:
    """One skill of :func:`train_skills`: where its files are and what its manifest
    records (``cached``: it was up to date, and not retrained)."""

    name: str
    weights: str
    manifest_path: str
    manifest: dict
    cached: bool

    @property
    def steps(self) -> int:
        return int(self.manifest["training"]["steps"])

    @property
    def score(self) -> dict:
        """mean, std and episodes of the declared reward's return, and the environment's
        own return (env_mean, env_std), the skill acting with its mean action."""
        return dict(self.manifest["score"])


def train_skills(
    path: str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    names: list | tuple | None = None,
    force: bool = False,
    progress: Callable[[str, int, float | None], None] | None = None,
    on_start: Callable[[SkillSpec], None] | None = None,
    command: str | None = None,
) -> list:
    """Train the skills the file at ``path`` declares (``names``: only these), each in
    its declared directory (``dir``, default ``skills/`` beside the file) or in ``out``.
    Returns a :class:`TrainedSkill` per skill.  ``progress(name, steps, mean_return)``
    follows every PPO update; ``on_start(spec)`` precedes each skill that is trained;
    ``command`` is what the manifests record as having made them."""
    from btc.runtime.train.skill_ppo import EVAL_SEED, RECIPE, train
    from btc.runtime.train.skill_weights import save

    path = os.fspath(path)
    program = load_skills(path)
    specs = list(program.skills.values())
    if not specs:
        raise CompileError(None, "this file declares no skill: add skill NAME { env = gym(…)  reward = … }", path=path)
    if names:
        unknown = [n for n in names if n not in program.skills]
        if unknown:
            raise CompileError(None, f"no skill '{unknown[0]}' in this file; its skills are " + ", ".join(program.skills), path=path)
        specs = [s for s in specs if s.name in names]
    if out is not None:
        specs = [dataclasses.replace(s, directory=os.fspath(out)) for s in specs]
    made = command or f"btc.train_skills({path!r}" + (f", {os.fspath(out)!r})" if out is not None else ")")
    results = []
    for spec in specs:
        if not force:
            try:
                manifest = read_manifest(spec)
                results.append(TrainedSkill(spec.name, spec.weights_path, spec.manifest_path, manifest, cached=True))
                continue
            except SkillError:
                pass  # missing or stale: train it
        try:  # before training: a directory that cannot be written would lose the trained weights
            check_output_dir(spec.directory, True)
        except CompileError as e:
            raise CompileError(spec.where, f"skill '{spec.name}': {e.message}") from None
        if on_start is not None:
            on_start(spec)
        report = None if progress is None else (lambda steps, mean, name=spec.name: progress(name, steps, mean))
        try:
            trained = train(spec, report)
        except SkillError as e:
            raise CompileError(spec.where, f"training skill '{spec.name}' failed: {e}") from None
        os.makedirs(spec.directory, exist_ok=True)
        save(trained.policy, spec.weights_path)
        manifest = _manifest(spec, trained, made, path, RECIPE, EVAL_SEED)
        tmp = f"{spec.manifest_path}.tmp{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(manifest, f, indent=2)
            f.write("\n")
        os.replace(tmp, spec.manifest_path)
        results.append(TrainedSkill(spec.name, spec.weights_path, spec.manifest_path, manifest, cached=False))
    return results


def _manifest(spec: SkillSpec, trained, command: str, path: str, recipe, eval_seed: int) -> dict:
    import torch

    from btc import __version__

    return {
        "format": FORMAT,
        "skill": spec.name,
        "declaration": spec.declaration(),
        "declaration_sha256": spec.declaration_sha256(),
        "weights": {"file": os.path.basename(spec.weights_path), "sha256": file_sha256(spec.weights_path), "tensors": spec.layer_shapes()},
        "training": {
            "algorithm": "ppo",
            "steps": trained.steps,
            "budget": spec.steps,
            "seconds": round(trained.seconds, 3),
            "recipe": {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(recipe).items()},
        },
        "score": {
            "mean": trained.score_mean,
            "std": trained.score_std,
            "episodes": trained.episodes,
            "env_mean": trained.env_return_mean,
            "env_std": trained.env_return_std,
            "seed": eval_seed,
            "action": "the policy's mean, clipped to the action space",
        },
        "command": command,
        "source": {"file": os.path.basename(path), "sha256": file_sha256(path) if os.path.exists(path) else None},
        "btc_version": __version__,
        "torch_version": torch.__version__,
        "python": platform.python_version(),
    }
