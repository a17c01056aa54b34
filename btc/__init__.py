"""btc, a behavior tree compiler: a task, a grammar of behavior trees and node
definitions in a ``.bt`` file in; a synthesized, scored, discrete tree out, printed for
people and generated as Python, C or BehaviorTree.CPP code.

    import btc
    program = btc.load("examples/cartpole.bt")
    result = btc.synthesize(program, search=20000)
    print(result.score.mean, btc.show(result))
    btc.export(result, "c", out="build/")

The package's parts live in the repository's top-level folders: ``grammar/`` (the
language's lark grammar), ``compiler/`` (front end, lowering, backends, CLI), ``runtime/``
(what runs a compiled tree, numpy only), ``runtime/train/`` (what trains one, torch) and
``stdlib/`` (the standard node library).  This module is the contract; docs/api.md
documents it.
"""

__version__ = "0.2.0"

from btc import _kernels  # noqa: F401  (first: it pins PyTorch's CPU kernels before any tensor operation)
from btc._api import (
    Policy,
    Polished,
    Synthesis,
    configure,
    derivation_graph,
    evaluate,
    export,
    history_features,
    input_vector,
    load,
    loads,
    polish,
    show,
    soft_inputs,
    soft_model,
    sweep,
    sweep_table,
    synthesize,
)
from btc._skills import TrainedSkill, train_skills
from btc.compiler import CompileError, Program
from btc.compiler.backends import TARGETS
from btc.runtime.envs import register_btc as _register_btc
from btc.runtime.evaluate import Score
from btc.runtime.train.config import Extract, SynthConfig, settings_table
from btc.runtime.tree import Tree

_register_btc()  # btc's own gymnasium ids (btc/HalfCheetahHurdle-v0): gym.make works after import btc

__all__ = [
    "TARGETS",
    "CompileError",
    "Extract",
    "Policy",
    "Polished",
    "Program",
    "Score",
    "SynthConfig",
    "Synthesis",
    "TrainedSkill",
    "Tree",
    "__version__",
    "configure",
    "derivation_graph",
    "evaluate",
    "export",
    "history_features",
    "input_vector",
    "load",
    "loads",
    "polish",
    "settings_table",
    "show",
    "soft_inputs",
    "soft_model",
    "sweep",
    "sweep_table",
    "synthesize",
    "train_skills",
]
