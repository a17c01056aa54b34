"""Removing trivially redundant control structure from a tree without changing what it
does.

Two rewrites, applied bottom-up until none applies:

- a ``seq`` or ``fallback`` with one child is that child: it ticks the child and passes
  its status up unchanged;
- a ``seq`` directly inside a ``seq`` (a ``fallback`` inside a ``fallback``) is spliced
  into its parent: the inner node stops where the outer would have stopped, with the
  same status, so the leaves tick in the same order and return the same statuses.

Neither rewrite changes which leaves tick, in which order, nor any status, so the tick's
action (the first action that runs) and every history feature (which depends on the
inputs only) are unchanged: the hard semantics is the same on every state.  A control
node with no children is left as it is (it has a meaning: ``seq {}`` succeeds,
``fallback {}`` fails).  Leaves are kept as the same objects.
"""

from __future__ import annotations

from .tree import CONTROL, Fallback, Sequence


def simplify(node):
    if not isinstance(node, CONTROL):
        return node
    children = []
    for child in node.children:
        child = simplify(child)
        if type(child) is type(node):
            children.extend(child.children)
        else:
            children.append(child)
    if len(children) == 1:
        return children[0]
    return Sequence(children) if isinstance(node, Sequence) else Fallback(children)
