"""The BehaviorTree.CPP v4 backend: the tree as BT.CPP XML, and a C++ header that
implements its node types and registers them with ``BT::BehaviorTreeFactory``.

- Control nodes are ReactiveSequence / ReactiveFallback: the policy re-ticks from the
  root every step, and btc's nodes all finish in the tick that starts them.
- One node type per call signature (node definition and argument expressions); each
  call site is an instance whose learned parameters are input ports (numbers separated
  by ``;``, matrices row-major, printed so that they read back exactly).
- A ``Context`` holds what the nodes read: the observation, the task's inputs, and the
  tick's action.  ``observe(obs)`` computes the inputs and advances every history
  feature of every node instance — all of them, ticked or not, as btc's semantics
  requires — so call it once before each ``tickOnce()``; ``action()`` then gives the
  first action node's value (or the default), like every other backend.
- A skill that the nodes (or the task's inputs) call is the C backend's constant arrays
  and function, ``inline`` at namespace scope: once per header.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from btc.runtime.tree import CONTROL, Fallback, leaves, structure

from .._format import c_double, exact
from .._print import expr_text
from .._source import CompileError
from ._cpp_names import CPP_GLOBAL_NAMES
from ._ops import Act, Cond, Lowered, lower_inputs, lower_leaf, size
from ._templates import render
from .c import CWriter, check_identifier, obs_fill, obs_params, skill_definitions

# The node IDs that BehaviorTree.CPP 4.10's factory registers itself: the 42 calls of
# registerNodeType in BehaviorTreeFactory's constructor (src/bt_factory.cpp), in order.
FACTORY_IDS = (
    "Fallback AsyncFallback Sequence AsyncSequence SequenceWithMemory Parallel ParallelAll ReactiveSequence "
    "ReactiveFallback IfThenElse WhileDoElse TryCatch Inverter RetryUntilSuccessful KeepRunningUntilFailure Repeat "
    "Timeout Delay RunOnce ForceSuccess ForceFailure AlwaysSuccess AlwaysFailure Script ScriptCondition SetBlackboard "
    "Sleep UnsetBlackboard SubTree Precondition Switch2 Switch3 Switch4 Switch5 Switch6 LoopInt LoopBool LoopDouble "
    "LoopString WasEntryUpdated SkipUnlessUpdated WaitValueUpdate"
).split()
# Node IDs that a generated type must not take: the factory's, ``SequenceStar`` (registered
# when BT.CPP is built with USE_BTCPP3_OLD_NAMES), ``Root`` (refused as a model name by
# the XML parser), Groot's ``ManualSelector`` and ``EntryUpdated``, and the header's own
# classes.
BUILTIN_IDS = frozenset(FACTORY_IDS) | {"SequenceStar", "Root", "ManualSelector", "EntryUpdated", "Context", "HistoryNode"}
# Names the XML parser refuses as a tree's ID whatever is registered (validateModelName).
RESERVED_TREE_IDS = frozenset({"Root", "root"})
RESERVED_PORTS = frozenset(
    ["name", "ID", "_autoremap", "_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess", "_onFailure", "_onHalted", "_post"]
)


def port_name(param: str, taken: set) -> str:
    """A BT.CPP port name for a parameter: it must start with a letter and not be a
    reserved attribute, so ``_k`` becomes ``p_k`` and ``name`` becomes ``p_name``."""
    name = param if param[0].isalpha() and param not in RESERVED_PORTS else f"p{param if param.startswith('_') else '_' + param}"
    while name in taken:
        name += "_"
    return name


def type_id(node_name: str, taken: set) -> str:
    """CamelCase of the node's name (``const_`` → ``Const``), made unique."""
    base = "".join(part[:1].upper() + part[1:] for part in node_name.split("_") if part) or "Node"
    if base in BUILTIN_IDS or base in CPP_GLOBAL_NAMES:  # a class ``EOF`` or ``BT`` would not compile
        base += "Node"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}{k}", k + 1
    return name


def check_tree_id(name: str, types: list) -> None:
    """Refuse (rather than silently rename) a tree name that BT.CPP refuses as the ID of
    a ``<BehaviorTree>`` when it loads the XML: ``Root``, or the ID of a registered node
    type — its own built-ins and the types that this export registers; and one that
    cannot be the header's global namespace: ``std``, or a name that the headers declare
    at global scope (``sin``, ``printf``, ``time``, ``EOF``, ``BT``: _cpp_names.py)."""
    reason = None
    if name in RESERVED_TREE_IDS:
        reason = f"BehaviorTree.CPP reserves '{name}'"
    elif name in FACTORY_IDS or name == "SequenceStar":
        reason = "BT.CPP refuses a tree whose ID is a registered node type, and BT.CPP registers this one itself"
    elif name == "std":
        reason = "the header's namespace would reopen namespace std, which C++ forbids"
    elif name == "BT":
        reason = "the header's namespace would reopen BehaviorTree.CPP's namespace BT"
    elif name in CPP_GLOBAL_NAMES:
        reason = (
            "the header's namespace would clash with a name that the C and C++ standard headers or BehaviorTree.CPP's "
            "declare at global scope (a function, type, variable, macro or namespace)"
        )
    else:
        for t in types:
            if t.id == name:
                reason = f"BT.CPP refuses a tree whose ID is a registered node type, and the export registers this one (for {t.label})"
    if reason:
        raise CompileError(None, f"'{name}' cannot name the BehaviorTree.CPP tree: {reason}; pass --name NAME with another name")


@dataclass(eq=False)
class NodeType:
    id: str
    kind: str  # "condition" | "action"
    label: str  # the call signature without parameters, for comments
    ports: list  # (port name, param name, shape)
    low: Lowered  # the representative call site, lowered on its own


def generate(task, tree, name: str) -> dict:
    check_identifier(name, "C++")
    sites = leaves(tree.root)
    types: dict = {}
    site_type = []
    for leaf in sites:
        key = structure(leaf)[:3]
        if key not in types:
            low = lower_leaf(task, leaf)
            taken: set = set()
            ports = []
            for spec in leaf.node.params:
                port = port_name(spec.name, taken)
                taken.add(port)
                ports.append((port, spec.name, tuple(spec.shape)))
            signature = f"{leaf.node.name}(" + ", ".join(expr_text(e) for e in leaf.args.values()) + ")"
            types[key] = NodeType(type_id(leaf.node.name, {t.id for t in types.values()}), leaf.kind, signature, ports, low)
        site_type.append(types[key])
    check_tree_id(name, list(types.values()))
    xml = _xml(tree, name, sites, site_type, list(types.values()))
    header = _header(task, name, list(types.values()))
    return {f"{name}.xml": xml, f"{name}_nodes.hpp": header}


# ---- XML ------------------------------------------------------------------------------


def _xml(tree, name: str, sites: list, site_type: list, types: list) -> str:
    numbers = {id(leaf): k for k, leaf in enumerate(sites)}
    lines: list = []
    _xml_node(tree.root, 2, lines, numbers, site_type)
    models = []
    for t in types:
        tag = "Condition" if t.kind == "condition" else "Action"
        ports = [
            f"            <input_port name={quoteattr(p)}>{escape(_describe(shape))}, learned parameter {escape(param)} of {escape(t.label)}</input_port>"
            for p, param, shape in t.ports
        ]
        if ports:
            models.append(f"        <{tag} ID={quoteattr(t.id)}>\n" + "\n".join(ports) + f"\n        </{tag}>")
        else:
            models.append(f"        <{tag} ID={quoteattr(t.id)}/>")
    return render("btcpp.xml.j2", name=quoteattr(name), tree="\n".join(lines), models="\n".join(models))


def _xml_node(node, level: int, lines: list, numbers: dict, site_type: list) -> None:
    pad = "    " * level
    if isinstance(node, CONTROL):
        tag = "ReactiveFallback" if isinstance(node, Fallback) else "ReactiveSequence"
        lines.append(f"{pad}<{tag}>")
        for child in node.children:
            _xml_node(child, level + 1, lines, numbers, site_type)
        lines.append(f"{pad}</{tag}>")
        return
    k = numbers[id(node)]
    t = site_type[k]
    attrs = [f"name={quoteattr(f'{node.node.name}_{k}')}"]
    for port, param, _ in t.ports:
        attrs.append(f"{port}={quoteattr(_port_value(node.params[param]))}")
    lines.append(f"{pad}<{t.id} " + " ".join(attrs) + "/>")


def _port_value(value) -> str:
    value = np.asarray(value, dtype=np.float64)
    if value.ndim == 0:
        return exact(value)
    return ";".join(exact(v) for v in value.reshape(-1))


def _describe(shape: tuple) -> str:
    if shape == ():
        return "real"
    if len(shape) == 1:
        return f"vec[{shape[0]}]"
    return f"mat[{shape[0]}, {shape[1]}] row-major"


# ---- C++ ------------------------------------------------------------------------------


def _header(task, name: str, types: list) -> str:
    action = task.action
    helpers: set = {"argmax"} if action.discrete else {"max", "min"}
    inputs = lower_inputs(task)
    w = CWriter(inputs, state="")
    observe = []
    for op in inputs.input_ops:
        observe += w.op(op)
    members = []
    for inp in task.inputs:
        var = inputs.inputs[inp.name]
        n = size(inp.expr.shape)
        members.append(f"double input_{inp.name}[{n}] = {{}};  // {inp.name}")
        observe.append(f"for (int i = 0; i < {n}; ++i) input_{inp.name}[i] = {w.at(var, 'i')};")
    helpers |= w.helpers
    context_consts = [_member_const(w, var) for var in inputs.consts if not inputs.is_scalar_const(var) and var in w.used]
    classes = []
    skills = dict(inputs.skills)
    for t in types:
        c = _node_class(task, t)
        helpers |= c.pop("helpers")
        classes.append(c)
        for skill, weights in t.low.skills.items():
            skills.setdefault(skill, weights)
    return render(
        "btcpp_nodes.hpp.j2",
        name=name,
        task=task,
        discrete=action.discrete,
        obs_dim=size(task.obs_shape),
        n=action.n,
        default=action.default,
        low=[c_double(v) for v in np.broadcast_to(action.low, (action.n,))] if not action.discrete else [],
        high=[c_double(v) for v in np.broadcast_to(action.high, (action.n,))] if not action.discrete else [],
        members=members,
        context_consts=context_consts,
        observe=observe,
        obs_params=", ".join(p[0] for p in obs_params(task)) if task.obs_fields else "",
        obs_fill=obs_fill(task, "flat", "static_cast<float>"),
        env_actions=", ".join(str(a) for a in action.env_actions),
        classes=classes,
        helpers=sorted(helpers),
        storage="inline",
        skills=skill_definitions(skills.values(), const="inline constexpr double", storage="inline"),
    )


def _member_const(w: CWriter, var: str) -> str:
    return w.const_decl(var).replace("static const double", "static constexpr double", 1)


def _node_class(task, t: NodeType) -> dict:
    low = t.low
    rename = {var: f"ctx_->input_{name}" for name, var in low.inputs.items() if var.startswith("in_")}
    rename["obs"] = "ctx_->obs"
    w = CWriter(low, state="", rename=rename, declare_features=False)
    reads = []
    for port, param, shape in t.ports:
        var = f"p0_{param}"
        if shape == ():
            reads.append(f'const double {var} = btc_scalar(*this, "{port}");')
        else:
            reads.append(f"double {var}[{size(shape)}];")
            reads.append(f'btc_vector(*this, "{port}", {var}, {size(shape)});')
    update = []
    for op in low.prelude:
        update += w.op(op)
    for f in low.features:
        update += w.history(f)
    step = low.root
    assert isinstance(step, (Cond, Act))  # a lone call site lowers to one step
    body = []
    for op in step.ops:
        body += w.op(op)
    if isinstance(step, Act):
        body += [f"ctx_->act({w.ref(step.value)});", "return BT::NodeStatus::SUCCESS;"]
    else:
        body.append(f"return {w.ref(step.score)} >= 0.0 ? BT::NodeStatus::SUCCESS : BT::NodeStatus::FAILURE;")
    consts = [_member_const(w, var) for var in low.consts if var not in low.params and not low.is_scalar_const(var) and var in w.used]
    features = []
    for f in low.features:
        n = size(f.shape)
        features.append(f"double {f.var}{'' if f.shape == () else f'[{n}]'} = {{}};  // {f.op}, this tick")
        features.append(f"double {f.state}[{n}];")
    return {
        "id": t.id,
        "base": "BT::ConditionNode" if t.kind == "condition" else "BT::SyncActionNode",
        "label": t.label,
        "ports": [
            (p, "std::vector<double>" if shape else "double", _describe(shape) + f", learned parameter {param}")
            for p, param, shape in t.ports
        ],
        "history": bool(low.features),
        "states": [(f.state, size(f.shape)) for f in low.features],
        "features": features,
        "consts": consts,
        "reads": reads,
        "advance": update,
        "body": body,
        "helpers": set(w.helpers),
    }


__all__ = ["generate", "port_name", "type_id", "check_tree_id", "BUILTIN_IDS", "FACTORY_IDS"]
