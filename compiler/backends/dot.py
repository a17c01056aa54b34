"""The Graphviz backend, with behavior tree conventions: a fallback is a ``?`` box, a
sequence a ``→`` box, a condition an ellipse with its formula (as ``btc show`` prints
it), an action a box; children in tick order, left to right."""

from __future__ import annotations

import shutil
import subprocess

from btc.runtime.tree import CONTROL, Fallback

from .._show import label
from .._source import CompileError
from ._templates import render


def generate(task, tree, name: str) -> dict:
    return {f"{name}.dot": dot_text(task, tree, name)}


def dot_text(task, tree, name: str | None = None) -> str:
    nodes: list[tuple[str, str]] = []  # (id, attributes)
    edges: list[tuple[str, str]] = []  # (from id, to id)
    _walk(tree.root, task, nodes, edges)
    name = name or tree.name
    return render("tree.dot.j2", title=name, name=_quote(name), nodes=nodes, edges=edges)


def _walk(node, task, nodes: list, edges: list) -> str:
    me = f"n{len(nodes)}"
    if isinstance(node, CONTROL):
        text = "?" if isinstance(node, Fallback) else "→"
        nodes.append((me, f"label={_quote(text)}, shape=box, width=0.4, height=0.4, fixedsize=true, fontsize=16"))
        for child in node.children:
            edges.append((me, _walk(child, task, nodes, edges)))
        return me
    style = "shape=ellipse" if node.kind == "condition" else 'shape=box, style="rounded,filled", fillcolor="#e8f0fe"'
    nodes.append((me, f"label={_quote(label(node, task))}, {style}"))
    return me


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def svg(dot_source: str) -> str:
    """Render with the graphviz ``dot`` program, which must be installed."""
    exe = shutil.which("dot")
    if exe is None:
        raise CompileError(
            None,
            "rendering SVG needs Graphviz's `dot` program, which is not installed: "
            "apt-get install graphviz (or brew install graphviz), or use --format dot",
        )
    done = subprocess.run([exe, "-Tsvg"], input=dot_source, capture_output=True, text=True)
    if done.returncode != 0:
        raise CompileError(None, f"graphviz failed: {done.stderr.strip()}")
    return done.stdout
