"""btc pins PyTorch's CPU kernels to AVX2 (btc/_kernels.py), so that AVX2 and AVX-512
machines train the same tree from the same seed.  Each check runs a fresh interpreter:
PyTorch fixes its kernels for the whole process at its first tensor operation."""

import os
import subprocess
import sys

import pytest
from conftest import EXAMPLES

from btc._kernels import _has_avx2

needs_avx2 = pytest.mark.skipif(not _has_avx2(), reason="the CPU has no AVX2 kernels to pin")


def run(code: str, **env: str) -> str:
    environ = {k: v for k, v in os.environ.items() if k != "ATEN_CPU_CAPABILITY"} | env
    return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, check=True).stdout.strip()


@needs_avx2
def test_importing_btc_pins_the_avx2_kernels():
    assert run("import btc, torch; print(torch.backends.cpu.get_cpu_capability())") == "AVX2"
    # in time even when torch came first, as long as no tensor operation ran before btc
    assert run("import torch, btc; print(torch.backends.cpu.get_cpu_capability())") == "AVX2"


def test_a_capability_the_user_set_wins():
    assert run("import btc, torch; print(torch.backends.cpu.get_cpu_capability())", ATEN_CPU_CAPABILITY="default") == "DEFAULT"


SYNTH = f"""
import hashlib, btc
result = btc.synthesize(btc.load({str(EXAMPLES / "cartpole.bt")!r}), search=1024, finetune=0, eval_episodes=1)
rows = [{{k: v for k, v in row.items() if k != "seconds"}} for row in result.metrics]  # losses, full precision
print(hashlib.sha256(repr(rows).encode()).hexdigest())
"""


@pytest.mark.skipif(run("import torch; print(torch.backends.cpu.get_cpu_capability())") != "AVX512", reason="needs an AVX-512 CPU")
def test_on_an_avx512_cpu_the_tree_is_the_avx2_one_not_the_native_one():
    pinned, avx2, native = (run(SYNTH, **env) for env in ({}, {"ATEN_CPU_CAPABILITY": "avx2"}, {"ATEN_CPU_CAPABILITY": "avx512"}))
    assert pinned == avx2
    assert native != avx2, "the AVX-512 kernels trained as the AVX2 ones: this check no longer shows the pin matters"
