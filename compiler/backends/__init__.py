"""Code generation: a discrete tree → Python, C, BehaviorTree.CPP or Graphviz source.

Every backend is a module with one function, ``generate(task, tree, name) -> {file name:
text}``, listed once in :data:`TARGETS` (the CLI's ``--target`` choices come from it).
The backends read only the tree IR (runtime/tree.py) and the expression IR
(runtime/expr.py); :mod:`._ops` lowers both into straight-line ops and a control
skeleton that the code generators share (a skill call is one op, and the skill's weights
are written once per generated module).  docs/export.md describes each target's API.
"""

from __future__ import annotations

import importlib
import os

from .._source import CompileError

# target → what it generates; the module of the same name holds its generate()
TARGETS = {
    "python": "a standalone Python module (numpy)",
    "c": "C99: a header and a source file, no heap",
    "btcpp": "BehaviorTree.CPP v4: the tree's XML and a C++ header of its nodes",
    "dot": "Graphviz source",
}


def export(program, tree, target: str, name: str | None = None) -> dict[str, str]:
    """The generated files, ``{file name: text}``, for ``tree`` of ``program`` (its task
    gives the observation and action spaces).  ``name`` (default: the tree's name) names
    the files and the generated identifiers."""
    if target not in TARGETS:
        raise CompileError(None, f"unknown export target '{target}'; the targets are " + ", ".join(TARGETS))
    backend = importlib.import_module(f"{__name__}.{target}")
    name = name or tree.name
    if not name or name in (".", "..") or "/" in name or "\\" in name:
        raise CompileError(None, f"the name '{name}' names the exported files, so it cannot be a path: choose their folder with -o")
    try:
        return backend.generate(program.task, tree, name)
    except ValueError as e:  # a non-finite parameter cannot be printed
        raise CompileError(None, f"cannot export tree '{tree.name}': {e}") from None


def write_files(files: dict[str, str], out: str, force: bool = False, flag: str = "--force", option: str = "-o") -> list[str]:
    """Write generated files under ``out``: a directory, or for one file its path.
    Returns the paths.  Several files need a directory (``-o x.c`` for the C target's
    two files is refused); an existing file is refused unless ``force``.  ``flag`` and
    ``option`` are what the caller calls ``force`` and ``out``, for the messages."""
    one = len(files) == 1
    if not one and os.path.isfile(out):
        names = " and ".join(files)
        raise CompileError(None, f"{option} {out} is a file: this target writes {names}, so {option} names a directory")
    if not one and os.path.splitext(out)[1] and not os.path.isdir(out):
        names = " and ".join(files)
        raise CompileError(
            None, f"{option} {out}: this target writes {names}, so {option} names a directory (e.g. {option} {os.path.splitext(out)[0]}/)"
        )
    if one and not out.endswith(os.sep) and not os.path.isdir(out):
        paths = {next(iter(files)): out}
    else:
        paths = {fname: os.path.join(out, fname) for fname in files}
    existing = [p for p in paths.values() if os.path.exists(p)]
    if existing and not force:
        raise CompileError(None, f"{existing[0]} exists: pass {flag} to overwrite it, or choose another {option}")
    written = []
    try:
        for fname, path in paths.items():
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(files[fname])
            written.append(path)
    except OSError as e:
        raise CompileError(None, f"cannot write {e.filename}: {e.strerror}") from None
    return written


__all__ = ["TARGETS", "export", "write_files"]
