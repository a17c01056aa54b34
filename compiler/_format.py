"""The one place numbers are turned into text, for every backend.

``exact`` gives the shortest decimal that parses back to the same 64-bit float, so
printed trees round-trip bit for bit; ``readable`` is for people."""

from __future__ import annotations

import math
from typing import SupportsFloat

import numpy as np


def exact(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot print non-finite number {x}")
    if x == 0:
        return "-0" if math.copysign(1.0, x) < 0 else "0"
    if x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(x)


def array_text(value, number) -> str:
    """A scalar or nested array as ``number`` prints each element: ``[[1, 2.5], [0, -3]]``."""
    value = np.asarray(value, dtype=np.float64)
    if value.ndim == 0:
        return number(value)
    return "[" + ", ".join(array_text(v, number) for v in value) + "]"


def exact_array(value) -> str:
    return array_text(value, exact)


def readable(x: float) -> str:
    x = float(x)
    if x == 0:
        return "0.00"
    if abs(x) >= 0.005:
        return f"{x:.2f}"
    return f"{x:.1e}"


def readable_array(value) -> str:
    return array_text(value, readable)


def c_double(x: SupportsFloat) -> str:
    """A C (and C++) double literal that reads back as exactly ``x``: ``exact``'s shortest
    round-trip decimal (compilers round decimal literals correctly), always spelt as a
    floating literal so integer division can never creep in; infinities (unbounded action
    boxes) as math.h's HUGE_VAL."""
    x = float(x)
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "-HUGE_VAL"
    return _floating(x)


def py_float(x: SupportsFloat) -> str:
    """A Python float literal that reads back as exactly ``x``; infinities as float("inf")."""
    x = float(x)
    if math.isinf(x):
        return 'float("inf")' if x > 0 else '-float("inf")'
    return _floating(x)


def _floating(x: float) -> str:
    """``exact(x)`` spelt as a floating literal (``3`` → ``3.0``)."""
    text = exact(x)
    return text if any(c in text for c in ".en") else text + ".0"
