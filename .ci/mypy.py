"""Run mypy on the package as it installs: pyproject.toml maps the top-level folders
(compiler/, runtime/, grammar/, stdlib/) into ``btc``, which mypy cannot follow through
an editable install, so this lays out the same tree of symlinks and checks that."""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PARTS = {"compiler": "compiler", "runtime": "runtime", "grammar": "grammar", "stdlib": "stdlib"}

with tempfile.TemporaryDirectory() as tmp:
    package = Path(tmp) / "btc"
    package.mkdir()
    for path in (ROOT / "btc").glob("*.py"):
        (package / path.name).symlink_to(path)
    for name, folder in PARTS.items():
        (package / name).symlink_to(ROOT / folder, target_is_directory=True)
    command = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"), "-p", "btc", *sys.argv[1:]]
    sys.exit(subprocess.call(command, cwd=tmp, env={**os.environ, "MYPYPATH": tmp}))
