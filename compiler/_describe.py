"""What ``btc check`` prints about a program."""

from __future__ import annotations

from btc.runtime.tree import count_nodes, count_params

from ._exprs import describe, describe_obs
from ._lower import label


def describe_program(program, graph) -> str:
    lines = [f"{program.path}: ok"]
    task = program.task
    if task is not None:
        act = task.action
        if act.discrete:
            names = f" ({', '.join(act.names)})" if act.names else ""
            action = f"{act.n} discrete actions{names}"
        else:
            action = (
                f"continuous action vec[{act.n}] in [{', '.join(f'{l:g}' for l in act.low)}] .. [{', '.join(f'{h:g}' for h in act.high)}]"
            )
        obs = describe_obs(task)
        if act.env_actions:
            action += " of the environment's " + ", ".join(str(a) for a in act.env_actions)
        lines.append(f"task {task.name}: {task.env_id}, observation {obs}, {action}")
        lines.append("inputs:")
        width = max(len(i.name) for i in task.inputs)
        for i in task.inputs:
            comps = f"  {', '.join(i.components)}" if i.components else ""
            lines.append(f"  {i.name:<{width}}  {describe(i.expr.shape)}{comps}")
        if task.reports:
            lines.append("reports (at each episode's end): " + ", ".join(r.name for r in task.reports))
    if program.skills:
        lines.append("skills:")
        lines += _skill_lines(program.skills, program.path)
    if program.grammar is not None:
        g = program.grammar
        lines.append(f"grammar (start symbol {g.start}):")
        width = max(len(n) for n in g.rules)
        for name, prods in g.rules.items():
            lines.append(f"  {name:<{width}} := " + " | ".join(label(p) for p in prods))
    if graph is not None:
        lines.append(
            f"derivation graph at depth {graph.depth}: {len(graph.positions)} nodes, {len(graph.sites)} node calls, "
            f"{graph.n_params()} parameters ({graph.n_arch_params()} architecture weights ω, {graph.n_node_params()} node parameters θ)"
        )
    for tree in program.trees:
        lines.append(f"tree {tree.name}: {count_nodes(tree.root)} nodes, {count_params(tree.root)} parameters")
    return "\n".join(lines)


def _skill_lines(skills: dict, path: str) -> list:
    """One line per skill: what it reads and acts, its policy, and its weights' state."""
    from btc.runtime.skills import SkillError, read_manifest

    width = max(len(name) for name in skills)
    lines = []
    for name, spec in skills.items():
        reads = spec.input_name if spec.input_text == spec.input_name else f"{spec.input_name} = {spec.input_text}"
        shape = f"{spec.env_id}, reads {describe(spec.in_shape)} ({reads}), acts vec[{spec.n_act}]"
        policy = f"mlp({', '.join(str(h) for h in spec.hidden)})"
        try:
            score = read_manifest(spec)["score"]
            state = f"trained: {spec.weights_path}, score {score['mean']:.2f} ± {score['std']:.2f} over {score['episodes']} episodes"
        except SkillError as e:
            state = f"not trained ({e}): btc skills {path}"
        lines.append(f"  {name:<{width}}  {shape}, {policy}, {spec.steps:,} steps; {state}")
    return lines


def describe_settings(config) -> str:
    """Every synth setting: its value in this file (marked where it is not the default),
    the default, the range and the meaning."""
    from btc.runtime.train.config import specs

    lines = ["synth settings (* set in this file):"]
    width = max(len(name) for name in specs())
    for s in specs().values():
        value = getattr(config, s.name)
        mark = "*" if value != s.default else " "
        shown = str(value)
        default = "" if value == s.default else f"  (default {s.default})"
        bound = f"  [{s.range_text}]" if s.range_text else ""
        lines.append(f" {mark}{s.name:<{width}}  {shown}{default}{bound}  {s.doc}")
    return "\n".join(lines)
