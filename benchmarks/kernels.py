"""Which CPU kernels a training run depends on: the same short CartPole search under
PyTorch's kernel choices (``ATEN_CPU_CAPABILITY``) and MKL's code paths (``MKL_CBWR``),
each in a fresh process; prints the sha256 of the trained graph.pt and the wall time.
Runs with the same hash trained the same weights, bit for bit.

    python benchmarks/kernels.py [--search 5000]

"btc's default" leaves both variables unset, so btc pins the AVX2 kernels itself
(btc/_kernels.py); run it on two machines and compare that row.
"""

import argparse
import datetime
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu  # benchmarks/_machine.py

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = [
    ("btc's default", {}),
    ("ATEN_CPU_CAPABILITY=avx2", {"ATEN_CPU_CAPABILITY": "avx2"}),
    ("ATEN_CPU_CAPABILITY=avx512", {"ATEN_CPU_CAPABILITY": "avx512"}),
    ("ATEN_CPU_CAPABILITY=default", {"ATEN_CPU_CAPABILITY": "default"}),
    ("ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX2", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"}),
    ("ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX512", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX512"}),
    ("ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=COMPATIBLE", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "COMPATIBLE"}),
]


def train(search: int, env: dict, out: Path) -> tuple[str, float, str]:
    environ = {k: v for k, v in os.environ.items() if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR")} | env
    command = [sys.executable, "-m", "btc", "synth", str(ROOT / "examples" / "cartpole.bt"), "-o", str(out)]
    command += ["--search", str(search), "--finetune", "0", "--episodes", "10"]
    start = time.perf_counter()
    subprocess.run(command, env=environ, check=True, capture_output=True)
    seconds = time.perf_counter() - start
    used = subprocess.run(
        [sys.executable, "-c", "import btc, torch; print(torch.backends.cpu.get_cpu_capability())"],
        env=environ,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    return hashlib.sha256((out / "graph.pt").read_bytes()).hexdigest()[:16], seconds, used


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--search", type=int, default=5000, help="search steps of each run")
    args = parser.parse_args()
    print(f"{cpu()}, {datetime.date.today()}; `btc synth examples/cartpole.bt --search {args.search} --finetune 0`")
    print("| setting | kernels PyTorch ran | graph.pt sha256 | wall |\n|---|---|---|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, env) in enumerate(SETTINGS):
            digest, seconds, used = train(args.search, env, Path(tmp) / str(i))
            print(f"| {name} | {used} | `{digest}` | {seconds:.1f} s |", flush=True)


if __name__ == "__main__":
    main()
