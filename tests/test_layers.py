"""The layering the folders promise: runtime/ runs a tree with numpy alone (no torch, no
compiler), runtime/train/ trains one without the compiler, and the public API loads,
scores, exports and runs a tree on a machine without torch."""

import ast
import subprocess
import sys
from pathlib import Path

from conftest import EXAMPLES, ROOT

BLOCK_TORCH = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ImportError("torch is blocked for this test")
sys.meta_path.insert(0, Block())
"""


def imports(path: Path) -> set:
    """Every module a file imports, relative imports resolved to btc.* names."""
    package = "btc." + ".".join(path.relative_to(ROOT).parent.parts)
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                out.add(".".join(base + ([node.module] if node.module else [])))
            else:
                out.add(node.module)
    return out


def test_the_runtime_imports_neither_torch_nor_the_compiler():
    for path in sorted((ROOT / "runtime").glob("*.py")):
        bad = {m for m in imports(path) if m.split(".")[0] == "torch" or m.startswith("btc.compiler") or m == "btc"}
        assert not bad, f"{path.name} imports {bad}"


def test_training_does_not_import_the_compiler():
    for path in sorted((ROOT / "runtime" / "train").glob("*.py")):
        bad = {m for m in imports(path) if m.startswith("btc.compiler") or m == "btc"}
        assert not bad, f"train/{path.name} imports {bad}"


def test_a_tree_loads_scores_exports_and_runs_without_torch(tmp_path):
    code = (
        BLOCK_TORCH
        + f"""
import gymnasium as gym
import btc
program = btc.load({str(EXAMPLES / "cartpole_hand.bt")!r})
assert btc.evaluate(program, episodes=3).mean == 500.0
assert set(btc.export(program, "c")) == {{"cartpole.h", "cartpole.c"}}
policy = btc.Policy(program)
env = gym.make("CartPole-v1")
obs, _ = env.reset(seed=0)
policy.reset()
assert policy.act(obs) in (0, 1)
from btc.compiler.cli import main
try:
    main(["check", {str(EXAMPLES / "cartpole.bt")!r}])
except SystemExit as e:
    assert e.code == 0, e.code
assert not [m for m in sys.modules if m == "torch" or m.startswith("torch.")]
print("ok")
"""
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")
