"""Imports the packages that scripts in this folder shadow.

Run as a script, a benchmark's folder comes first on ``sys.path``, where ``import mujoco``
(gymnasium imports the package for its MuJoCo environments) would find
benchmarks/mujoco.py and ``import minigrid`` (btc imports it for MiniGrid ids)
benchmarks/minigrid.py.  Importing this module first imports the real packages, with the
folder out of the way, so that later imports find them in ``sys.modules``.
"""

import sys
from pathlib import Path

_HERE = [p for p in sys.path if Path(p or ".").resolve() == Path(__file__).resolve().parent]
for _p in _HERE:
    sys.path.remove(_p)
try:
    import minigrid  # noqa: F401
    import mujoco  # noqa: F401
finally:
    sys.path[:0] = _HERE
