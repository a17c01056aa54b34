"""Time the README's install on a fresh copy: `python3 -m venv .venv && .venv/bin/pip
install -e '.[dev]'` in a clean clone of this repository (a temporary folder), wall clock.

    python benchmarks/install_time.py
"""

import datetime
import subprocess
import tempfile
import time
from pathlib import Path

from _machine import cpu  # benchmarks/_machine.py

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "btc"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        start = time.perf_counter()
        subprocess.run(["bash", "-c", "python3 -m venv .venv && .venv/bin/pip install -q -e '.[dev]'"], check=True, cwd=clone)
        seconds = time.perf_counter() - start
    print(f"fresh `pip install -e '.[dev]'`: {seconds:.0f} s ({cpu()}, {datetime.date.today()})")


if __name__ == "__main__":
    main()
