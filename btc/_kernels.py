"""One set of PyTorch CPU kernels on every x86-64 machine, so that a seed's tree does not
depend on the CPU it was trained on.

PyTorch picks its vectorised kernels (``exp``, reductions, ...) by the CPU's instruction
set the first time it runs one, and the AVX2 and AVX-512 versions round differently:
the same file and seed trained different trees on an AVX2 and an AVX-512 machine until
btc asked every machine for the AVX2 ones, which every x86-64 CPU since 2015 has
(docs/reproducibility.md has the measurements).  PyTorch reads ``ATEN_CPU_CAPABILITY``
when it first needs a kernel, not at import, so importing this module (``import btc``
does, first) pins them in time; a value the user set wins.
"""

from __future__ import annotations

import importlib
import os
import platform

KERNELS = "avx2"  # what btc asks PyTorch for where the CPU has it


def pin_kernels() -> None:
    """Ask PyTorch for its AVX2 kernels, unless ``ATEN_CPU_CAPABILITY`` is set already or
    the CPU lacks AVX2 or FMA (PyTorch would run them anyway, and crash)."""
    if "ATEN_CPU_CAPABILITY" not in os.environ and _has_avx2():
        os.environ["ATEN_CPU_CAPABILITY"] = KERNELS


def _has_avx2() -> bool:
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    features: dict = {}
    for module in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):  # numpy 2, numpy 1
        try:
            features = importlib.import_module(module).__cpu_features__  # numpy's own CPU feature table
            break
        except (ImportError, AttributeError):
            continue
    return bool(features.get("AVX2") and features.get("FMA3"))


pin_kernels()
