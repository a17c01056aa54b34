"""Pruning: drop the nodes of a tree that never ran over some evaluation episodes (the
paper, appendix H, drops the extraction's catch-all where it stays inactive).

Why the action cannot change on a tick that was counted: a control node ticks its
children left to right and stops at one of them, so the children that run in a tick are
a prefix of its children.  A child that never ran in any tick therefore has only
never-run siblings to its right: the never-run children form a suffix, and no counted
tick reached it.  Removing that suffix leaves every counted tick exactly as it was: the
same leaves run in the same order with the same statuses (a node never run leaves no
status behind), so the same first action decides the tick.  History features depend on
the inputs only, so the kept call sites' features are unchanged too.  A control node
all of whose children never ran never ran itself and goes with them.  Finally
:func:`~btc.runtime.simplify.simplify` removes the one-child controls pruning leaves
behind, which also changes nothing.

Counting uses the tick interpreter unchanged: every node is wrapped in a counting
extension node (``tick`` calls an unknown node's ``tick(Tick)`` method), and the wrapped
leaves are the tree's own objects, so call sites and history are exactly the policy's.
A tree the batched interpreter ticks exactly is counted by it instead, many episodes at
once (:mod:`..batch`): the same counts, faster.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..simplify import simplify
from ..tick import Tick, TreePolicy, tick
from ..tree import CONTROL, Fallback, Sequence, control_name, count_nodes


class _Counted:
    def __init__(self, node, inner, counts: dict):
        self.node = node  # the tree's node, whose id() keys the counts
        self.inner = inner  # the node to tick: the leaf itself, or a control of _Counted
        self.counts = counts

    def tick(self, t: Tick):
        self.counts[id(self.node)] = self.counts.get(id(self.node), 0) + 1
        return tick(self.inner, t)


def _wrap(node, counts: dict) -> _Counted:
    if isinstance(node, CONTROL):
        inner = type(node)([_wrap(c, counts) for c in node.children])
        return _Counted(node, inner, counts)
    return _Counted(node, node, counts)


class CountingPolicy(TreePolicy):
    """A :class:`TreePolicy` that also counts how often each node runs: ``counts`` maps
    ``id(node)`` to the number of ticks in which it ran, ``ticks`` counts the ticks."""

    def __init__(self, task, root):
        super().__init__(task, root)
        self.counts: dict = {}
        self.ticks = 0
        self._counted = _wrap(root, self.counts)

    def value(self, obs):
        inputs = self.task.input_values(obs)
        t = Tick(inputs, self.history.step(inputs), self.site_of)
        self.last_status = tick(self._counted, t)
        self.ticks += 1
        if t.action is None:
            return self.task.action.default_value()
        return t.action


@dataclass
class Dropped:
    path: tuple  # child indices from the root
    what: str  # "seq", "fallback" or the node's name
    kind: str  # "control", "condition" or "action"
    nodes: int  # nodes in the dropped subtree


@dataclass
class PruneReport:
    ticks: int
    episodes: int
    dropped: list = field(default_factory=list)
    nodes_before: int = 0
    nodes_after: int = 0
    needed: int = 0  # > 0: too few episodes to prune (it takes this many); nothing dropped

    def lines(self) -> list:
        if self.needed:
            return [
                f"pruning: skipped: {self.ticks} ticks over {self.episodes} episodes are too few to tell which nodes never run"
                f" (it prunes over {self.needed} or more episodes)"
            ]
        if not self.dropped:
            return [f"pruning: every node ran in {self.ticks} ticks over {self.episodes} episodes; nothing dropped"]
        out = [
            f"pruning: {len(self.dropped)} subtree(s) never ran in {self.ticks} ticks over {self.episodes} "
            f"episodes and were dropped ({self.nodes_before} → {self.nodes_after} nodes):"
        ]
        for d in self.dropped:
            where = "/".join(str(i) for i in d.path) or "root"
            out.append(f"  at {where}: {d.what} ({d.kind}, {d.nodes} node{'s' if d.nodes != 1 else ''})")
        return out


def drop_unrun(root, counts: dict, report: PruneReport):
    """The tree without the nodes ``counts`` never saw run, simplified."""

    def walk(node, path):
        if isinstance(node, CONTROL):
            kept = []
            for i, child in enumerate(node.children):
                if counts.get(id(child), 0) == 0:
                    kind = "control" if isinstance(child, CONTROL) else child.kind
                    what = control_name(child) if isinstance(child, CONTROL) else child.node.name
                    report.dropped.append(Dropped(path + (i,), what, kind, count_nodes(child)))
                else:
                    kept.append(walk(child, path + (i,)))
            return Sequence(kept) if isinstance(node, Sequence) else Fallback(kept)
        return node

    report.nodes_before = count_nodes(root)
    out = simplify(walk(root, ()))
    report.nodes_after = count_nodes(out)
    return out


def prune(task, root, episodes: int = 100, seed: int = 0, env_id: str | None = None, min_episodes: int = 1, progress=None):
    """Run ``episodes`` evaluation episodes (as :func:`~btc.runtime.evaluate.run_episodes`
    does: episode i from ``reset(seed=seed + i)``), then drop what never ran — unless they
    are fewer than ``min_episodes``: what a handful of episodes never reached may be what
    the next one needs.  Returns (pruned root, :class:`PruneReport`, the episodes' Score).
    ``progress(returns, steps)`` as each episode ends (:func:`~btc.runtime.evaluate.run_episodes`)."""
    from ..batch import run_batch
    from ..evaluate import run_episodes
    from ..tick import batchable

    if episodes > 1 and batchable(task, root):
        score, batched = run_batch(task, root, episodes, seed, env_id, count=True, progress=progress)
        counts, ticks = batched.counts, batched.ticks
    else:
        policy = CountingPolicy(task, root)
        score = run_episodes(policy, task, episodes=episodes, seed=seed, env_id=env_id, progress=progress)
        counts, ticks = policy.counts, policy.ticks
    report = PruneReport(ticks=ticks, episodes=episodes)
    if episodes < min_episodes:
        report.needed = min_episodes
        return root, report, score
    return drop_unrun(root, counts, report), report, score
