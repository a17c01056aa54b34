"""Result files' rows: each benchmark adds rows to its result file, a new row replacing the
one with the same key (task, method and seed, or the script's own).

Where rows record their machine (``row["machine"]``, :func:`_machine.cpu`), the machine is
part of the key: PyTorch's CPU kernels round differently on CPUs with other instruction
sets, so the same seed trains another tree on another kind of machine, and both rows stand."""

from collections.abc import Callable


def with_rows(rows: list, new: list, key: Callable[[dict], tuple]) -> list:
    """``rows`` with ``new`` added at the end, each replacing a row of ``rows`` with its key."""
    keys = {key(r) for r in new}
    return [r for r in rows if key(r) not in keys] + list(new)


def task_method_seed(row: dict) -> tuple:
    return (row["task"], row["method"], row["seed"])


def machine_of(row: dict) -> str:
    """The machine a row ran on; rows from before rows recorded it ran on :data:`EARLIER`."""
    return row.get("machine", EARLIER)


EARLIER = "Intel(R) Xeon(R) Processor, 2 cores"  # every run up to 2026-12-15
