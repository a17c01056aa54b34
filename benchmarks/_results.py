"""Result files' rows: each benchmark adds rows to its result file, a new row replacing the
one with the same key (task, method and seed, or the script's own)."""

from collections.abc import Callable


def with_rows(rows: list, new: list, key: Callable[[dict], tuple]) -> list:
    """``rows`` with ``new`` added at the end, each replacing a row of ``rows`` with its key."""
    keys = {key(r) for r in new}
    return [r for r in rows if key(r) not in keys] + list(new)


def task_method_seed(row: dict) -> tuple:
    return (row["task"], row["method"], row["seed"])
