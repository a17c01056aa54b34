"""btc pins PyTorch's CPU kernels to AVX2 (btc/_kernels.py), so that AVX2 and AVX-512
machines train the same tree from the same seed.  Each check runs a fresh interpreter:
PyTorch fixes its kernels for the whole process at its first tensor operation."""

import os
import subprocess
import sys

import pytest
from conftest import EXAMPLES

from btc._kernels import _has_avx2

CAPABILITY = "import btc, torch; print(torch.backends.cpu.get_cpu_capability())"


def run(code: str, **env: str) -> str:
    environ = {k: v for k, v in os.environ.items() if k != "ATEN_CPU_CAPABILITY"} | env
    return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, check=True).stdout.strip()


def test_importing_btc_pins_the_avx2_kernels_where_the_cpu_has_them():
    if not _has_avx2():  # an ARM or pre-2015 CPU: PyTorch would run AVX2 kernels anyway, and crash
        assert run("import btc, os; print(os.environ.get('ATEN_CPU_CAPABILITY'))") == "None"
        return
    assert run(CAPABILITY) == "AVX2"
    # in time even when torch came first, as long as no tensor operation ran before btc
    assert run("import torch, btc; print(torch.backends.cpu.get_cpu_capability())") == "AVX2"


def test_a_capability_the_user_set_wins():
    assert run(CAPABILITY, ATEN_CPU_CAPABILITY="default") == "DEFAULT"


SYNTH = f"""
import hashlib, btc
result = btc.synthesize(btc.load({str(EXAMPLES / "cartpole.bt")!r}), search=1024, finetune=0, eval_episodes=1)
rows = [{{k: v for k, v in row.items() if k != "seconds"}} for row in result.metrics]  # losses, full precision
print(hashlib.sha256(repr(rows).encode()).hexdigest())
"""


def test_training_follows_the_avx2_kernels_and_on_an_avx512_cpu_not_the_native_ones():
    if not _has_avx2():
        pytest.skip("the CPU has no AVX2 kernels to pin")
    pinned, avx2 = run(SYNTH), run(SYNTH, ATEN_CPU_CAPABILITY="avx2")
    assert pinned == avx2
    if run("import torch; print(torch.backends.cpu.get_cpu_capability())") == "AVX512":  # the native kernels differ only here
        native = run(SYNTH, ATEN_CPU_CAPABILITY="avx512")
        assert native != avx2, "the AVX-512 kernels trained as the AVX2 ones: this check no longer shows the pin matters"
