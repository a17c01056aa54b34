"""btc's compiler: .bt text → checked program → derivation graph, trees → text and code.

Stages live in small private modules; this is their public face:

- :func:`load` parses and checks a file into a :class:`Program` (task, node definitions,
  grammar, synth settings, trees), raising :class:`CompileError` for any mistake;
- :func:`lower` turns the program's grammar into the derivation graph at a depth bound;
- :func:`tree_text` / :func:`program_text` print trees back as .bt source;
- :func:`show_text` prints a tree for people.
"""

from ._check import Grammar, Program, load, load_text
from ._lower import lower
from ._print import program_text, tree_text
from ._show import show_text
from ._source import CompileError

__all__ = [
    "CompileError",
    "Grammar",
    "Program",
    "load",
    "load_text",
    "lower",
    "program_text",
    "show_text",
    "tree_text",
]
