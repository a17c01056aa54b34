"""What ``btc export`` and ``btc show --format`` do, for compiler/cli.py."""

from __future__ import annotations

import os

from .._source import CompileError
from . import export


def write_export(program, tree, target: str, out: str | None, name: str | None) -> list:
    """Write the generated files; returns what was written, or (no OUT, one file) the
    text to print.  OUT is a directory, or for a one-file target (python, dot) the file."""
    if target == "python" and name is None and out is not None and out.endswith(".py"):
        name = os.path.basename(out)[:-3]  # the module's own name, for its docstring's import
    files = export(program, tree, target, name)
    if out is None and len(files) == 1:
        return [next(iter(files.values()))]
    if out is None:
        out = "."
    if len(files) == 1 and not out.endswith(os.sep) and not os.path.isdir(out):
        paths = {next(iter(files)): out}
    else:
        paths = {fname: os.path.join(out, fname) for fname in files}
    written = []
    try:
        for fname, path in paths.items():
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(files[fname])
            written.append(path)
    except OSError as e:
        raise CompileError(None, f"cannot write {e.filename}: {e.strerror}") from None
    return [f"wrote {path}\n" for path in written]


def show_formatted(program, tree, fmt: str) -> str:
    from .._show import show_text
    from .dot import dot_text, svg

    if fmt == "text":
        return show_text(tree, program.task)
    source = dot_text(program.task, tree)
    return source if fmt == "dot" else svg(source)
