import importlib.util
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
GOLDEN = Path(__file__).resolve().parent / "golden"
UPDATE = bool(os.environ.get("BTC_UPDATE_GOLDEN"))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # a task with render_mode = "human" (a golden warning) opens no window


def golden(path: Path, actual: str) -> None:
    """Compare ``actual`` with the golden file; BTC_UPDATE_GOLDEN=1 rewrites it."""
    if UPDATE or not path.exists():
        if not UPDATE:
            pytest.fail(f"missing golden file {path}; run with BTC_UPDATE_GOLDEN=1 to create it")
        path.write_text(actual, encoding="utf-8")
    assert actual == path.read_text(encoding="utf-8")


def load_script(name: str, module: str | None = None):
    """benchmarks/NAME.py imported as a module (named ``module``, default NAME: a script
    named like a package it imports, minigrid.py, needs another name)."""
    module = module or name
    sys.path.insert(0, str(ROOT / "benchmarks"))  # the scripts import their helper _machine.py
    try:
        spec = importlib.util.spec_from_file_location(module, ROOT / "benchmarks" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        loaded = importlib.util.module_from_spec(spec)
        sys.modules[module] = loaded  # its dataclasses look their module up
        spec.loader.exec_module(loaded)
        return loaded
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
