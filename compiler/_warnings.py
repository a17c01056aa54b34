"""Warnings: settings and grammars that are legal but almost surely mistakes.

Each is a :class:`~._source.CompileWarning`, located where the mistake was written (a
setting of the synth block, a rule of the grammar) and reported like an error; nothing
else changes.  ``btc check`` and ``btc synth`` print them; ``Program.warnings`` lists
those of the file's own settings.
"""

from __future__ import annotations

from btc.runtime.envs import DEFAULT_STEP_LIMIT
from btc.runtime.train.config import SynthConfig

from ._grammar_check import Grammar, PCall, PControl, PSymbol, least_fixed_point, min_heights, tree_height
from ._source import CompileWarning


def program_warnings(program, config: SynthConfig | None = None) -> list:
    """The warnings for ``program`` run with ``config`` (default: its synth block).  A
    setting is located at the synth block where its value is the block's; one set
    elsewhere (``--set``, a keyword argument) is named without a place."""
    config = config or program.synth
    spans = {name: span for name, span in (program.synth_spans or {}).items() if getattr(program.synth, name) == getattr(config, name)}
    out = setting_warnings(config, spans, program.path)
    if _declares_nothing(program):
        out.append(CompileWarning(None, "the file declares nothing: write a task, a grammar, a tree, a skill or a node", path=program.path))
    if program.grammar is not None and program.task is not None:
        w = action_warning(program.grammar, config.depth, program.task, spans.get("depth"))
        if w is not None:
            out.append(w)
        out += unused_rule_warnings(program.grammar)
    if program.task is not None and program.task.step_limit is None:
        out.append(step_limit_warning(program.task, program.env_span, program.path))
    if program.task is not None and program.task.env_kwargs.get("render_mode") == "human":
        out.append(render_warning(program.task, program.env_span, program.path, config.search + config.finetune + config.polish))
    return out


def _declares_nothing(program) -> bool:
    """An empty file (or one of comments only): legal, as an empty import is, but not a
    file anyone means to check or synthesize."""
    nodes = [t for t in program.templates.values() if not t.from_stdlib]
    library = program.library_texts
    return not (program.task or program.grammar or program.trees or program.skills or nodes or library)


def render_warning(task, span, path: str, budget: int) -> CompileWarning:
    """gymnasium's ``render_mode = "human"`` draws every step in a window and waits for the
    environment's frame rate (CartPole: 50 steps a second), so a synthesis that would take
    a minute takes half an hour, with nothing said."""
    fps = render_fps(task.env_id)
    rate = f" ({fps:g} a second: the {budget:,} training steps would take {budget / fps / 60:,.0f} minutes)" if fps else ""
    return CompileWarning(
        span,
        f'render_mode = "human" draws every step in a window at {task.env_id}\'s frame rate{rate}, in training and in '
        "evaluation alike: leave it out, and record a tree's episodes with btc eval FILE --video DIR",
        path,
    )


def render_fps(env_id: str) -> float | None:
    """The frame rate ``env_id``'s environment class declares (None: it declares none)."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    try:
        entry = gym.spec(env_id).entry_point
        creator = load_env_creator(entry) if isinstance(entry, str) else entry
        fps = getattr(creator, "metadata", {}).get("render_fps")
    except Exception:  # a third-party id or entry point that does not say
        return None
    return float(fps) if fps else None


def step_limit_warning(task, span, path: str) -> CompileWarning:
    """An environment that declares no step limit ends an episode only when it ends it
    itself, and a tree that never reaches the goal (a deterministic one walking into a
    wall) would tick for ever: btc ends its episodes at a limit of its own
    (:data:`~btc.runtime.envs.DEFAULT_STEP_LIMIT`), which the task may not mean."""
    return CompileWarning(
        span,
        f"{task.env_id} declares no step limit, so btc ends its episodes after {DEFAULT_STEP_LIMIT:,} steps (a tree that never "
        f"reaches the end would tick for ever): add max_episode_steps = N to gym(...) to choose the limit",
        path,
    )


def setting_warnings(config: SynthConfig, spans: dict, path: str) -> list:
    """PPO's minibatches split the ``envs × rollout`` samples of an update; more
    minibatches than samples makes every minibatch one sample, and an epoch as many
    optimizer steps as there are samples — a run many times slower than meant."""
    batch = config.envs * config.rollout
    out = []
    for name, what in (("minibatches", "minibatch"), ("critic_minibatches", "critic minibatch")):
        n = getattr(config, name)
        if n <= batch:
            continue
        span = spans.get(name)
        out.append(
            CompileWarning(
                span,
                f"{name} = {n:,} is more than the {batch:,} samples of a PPO update (envs × rollout = {config.envs:,} × "
                f"{config.rollout:,}), so every {what} is a single sample and an epoch takes {batch:,} optimizer steps: "
                f"set {name} to at most {batch:,}, or raise envs or rollout",
                path,
            )
        )
    return out


def action_heights(grammar: Grammar) -> dict:
    """The least depth at which each nonterminal derives a complete tree that contains
    an action node (None: never).  Like :func:`min_heights`: a control node needs one
    child with an action and the others complete."""
    h = min_heights(grammar)

    def acting(p, a: dict):
        if isinstance(p, PCall):
            return 1 if p.node.kind == "action" else None
        if isinstance(p, PSymbol):
            return a[p.name]
        assert isinstance(p, PControl)
        best = None
        for i, c in enumerate(p.children):
            own = acting(c, a)
            rest = [tree_height(d, h) for j, d in enumerate(p.children) if j != i]
            if own is None or any(x is None for x in rest):
                continue
            need = 1 + max([own, *rest])
            best = need if best is None else min(best, need)
        return best

    return least_fixed_point(grammar, acting)


def _reachable(grammar: Grammar) -> list:
    """The nonterminals the start symbol reaches, in rule order."""
    seen = {grammar.start}
    stack = [grammar.start]

    def symbols(p):
        if isinstance(p, PSymbol):
            yield p.name
        elif isinstance(p, PControl):
            for c in p.children:
                yield from symbols(c)

    while stack:
        for p in grammar.rules[stack.pop()]:
            for name in symbols(p):
                if name not in seen:
                    seen.add(name)
                    stack.append(name)
    return [name for name in grammar.rules if name in seen]


def unused_rule_warnings(grammar: Grammar) -> list:
    """A rule that the start symbol never reaches takes no part in the search: a name
    misspelt where it is used, or a rule meant to be the start written below the first."""
    reached = set(_reachable(grammar))
    return [
        CompileWarning(
            grammar.spans[name],
            f"nonterminal '{name}' is never used: the start symbol '{grammar.start}' (the first rule's) does not reach it, "
            "so the search never builds it; use it in a production or remove the rule",
        )
        for name in grammar.rules
        if name not in reached
    ]


def _guards(grammar: Grammar) -> set:
    """Nonterminals written as a control node's child other than its last: a guard's
    place, where a condition is meant (``seq(Cond, BT)``)."""
    out: set = set()

    def visit(p):
        if isinstance(p, PControl):
            for c in p.children[:-1]:
                if isinstance(c, PSymbol):
                    out.add(c.name)
            for c in p.children:
                visit(c)

    for prods in grammar.rules.values():
        for p in prods:
            visit(p)
    return out


def action_warning(grammar: Grammar, depth: int, task, depth_span=None) -> CompileWarning | None:
    """A grammar none of whose trees (within ``depth``) runs an action node: every tick
    would take the default action, and the search would have nothing to learn.  Located
    at the action nonterminal — the bare alternative of the start symbol (``BT := … |
    Act``) that derives no action — or else at the start symbol; where trees with an
    action exist but only deeper, at ``depth``."""
    acts = action_heights(grammar)
    start = grammar.start
    need = acts[start]
    if need is not None and need <= depth:
        return None
    if task.action.discrete:
        default = f"the default action {task.action.name_of(task.action.default)}"
    else:
        default = "the zero action"
    if need is not None:
        return CompileWarning(
            depth_span or grammar.spans[start],
            f"no tree that '{start}' derives within depth {depth} runs an action node (the least depth at which one does is "
            f"{need}), so every tick would take {default}: raise depth",
        )
    silent = [name for name in _reachable(grammar) if acts[name] is None]
    guards = _guards(grammar)
    units = [p.name for p in grammar.rules[start] if isinstance(p, PSymbol) and p.name in silent and p.name not in guards]
    blame = units[0] if units else start
    if blame == start:
        consequence, fix = "no tree it derives ever acts", "add an action node, e.g. constant(), to a production"
    else:
        consequence, fix = f"no tree that '{start}' derives ever acts", f"make an action node one of {blame}'s productions, e.g. constant()"
    return CompileWarning(
        grammar.spans[blame],
        f"no production of '{blame}' can ever run an action node, so {consequence} and every tick would take {default}: {fix}",
    )
