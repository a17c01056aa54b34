"""The C backend: C99, a header and a source file, no heap, no globals but constants.

Everything is computed in double from the float observation, in the same operation order
as numpy: sums, dot products, norms and means use numpy's pairwise summation (exactly
its algorithm, so condition scores match bit for bit); matrix products are plain loops,
which may differ from numpy's BLAS in the last bits (continuous actions agree to ~1e-15
relative).  A skill is constant arrays and a function, ``btc_skill_NAME``, once per
source file however many call sites call it (:func:`skill_definitions`).
:class:`CWriter` is shared with the BehaviorTree.CPP backend, whose node bodies are the
same statements."""

from __future__ import annotations

import re

import numpy as np

from btc.runtime import expr as ir
from btc.runtime.task import keyed

from .._format import c_double
from .._source import CompileError
from ._ops import Act, Cond, Lowered, SkillWeights, lower_tree, size
from ._templates import indent, render

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split()
)
CPP_KEYWORDS = frozenset(
    "alignas alignof and and_eq asm bitand bitor bool catch char16_t char32_t char8_t class co_await co_return "
    "co_yield compl concept const_cast consteval constexpr constinit decltype delete dynamic_cast explicit export "
    "false friend mutable namespace new noexcept not not_eq nullptr operator or or_eq private protected public "
    "reinterpret_cast requires static_assert static_cast template this thread_local throw true try typeid typename "
    "using virtual wchar_t xor xor_eq".split()
)


def check_identifier(name: str, language: str = "C") -> None:
    """Refuse (rather than silently rename) a name that cannot prefix C identifiers."""
    reason = None
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        reason = "is not an identifier (letters, digits and _, not starting with a digit)"
    elif name in C_KEYWORDS or (language == "C++" and name in CPP_KEYWORDS):
        reason = f"is a {language} keyword"
    elif name.startswith("_"):
        reason = f"is reserved in {language} (names that start with _ are the implementation's at global scope)"
    if reason:
        raise CompileError(None, f"'{name}' cannot name the generated {language} code: it {reason}; pass --name NAME")


def generate(task, tree, name: str) -> dict[str, str]:
    low = lower_tree(task, tree, name)
    check_identifier(name)
    context = c_context(low, name)
    return {f"{name}.h": render("c_header.h.j2", **context), f"{name}.c": render("c_source.c.j2", **context)}


def c_context(low: Lowered, name: str) -> dict:
    task = low.task
    action = task.action
    w = CWriter(low, state="s->")
    prelude = []
    for op in low.input_ops + low.prelude:
        prelude += w.op(op)
    history = []
    for f in low.features:
        history += w.history(f)
    tree = w.tree(low.root, discrete=action.discrete)
    low_bounds = high_bounds = ""
    if not action.discrete:
        assert action.low is not None and action.high is not None  # a box has bounds
        low_bounds = ", ".join(c_double(v) for v in np.broadcast_to(action.low, (action.n,)))
        high_bounds = ", ".join(c_double(v) for v in np.broadcast_to(action.high, (action.n,)))
    return {
        "name": name,
        "task": task,
        "discrete": action.discrete,
        "obs_dim": size(task.obs_shape),
        "n": action.n,
        "default": action.default,
        "low": low_bounds,
        "high": high_bounds,
        # NAME_ACTION_<NAME> macros, unless two names differ only in case
        "action_names": list(action.names) if len({a.upper() for a in action.names}) == len(action.names) else [],
        "consts": [w.const_decl(var) for var in low.consts if not low.is_scalar_const(var) and var in w.used],
        "states": [(f.state, size(f.shape), f"{f.op} of call site {f.site}") for f in low.features],
        "helpers": sorted(w.helpers),
        "skills": indent(skill_definitions(low.skills.values()), 0),
        "prelude": indent(prelude, 1),
        "history": indent(history, 1),
        "tree": indent(tree, 1),
        "needs_ok": w.needs_ok,
        "reads_obs": "obs" in w.used,
        "obs_params": ", ".join(p[0] for p in obs_params(task)),
        "header_obs_params": ", ".join(p[0] for p in obs_params(task)).replace("*obs_f", "*obs"),
        "obs_fill": obs_fill(task, "obs"),
        "obs_fields": [(obs_label(key), name, n) for _, key, name, n in obs_params(task)] if task.obs_fields else [],
        "obs_kind": obs_kind(task) if task.obs_fields else "",
        "env_actions": ", ".join(str(a) for a in action.env_actions),
        "action_values": [action.env_action(i) for i in range(action.n)] if action.discrete else [],
    }


def skill_definitions(skills, const: str = "static const double", storage: str = "static") -> list:
    """Each skill's weights as ``const`` arrays ``SKILL_NAME_…`` and its policy as the
    function ``btc_skill_NAME(x, out)`` (``storage`` is ``static`` in C, ``inline`` in
    C++): loops over the arrays, the layers' outputs on the stack, no heap."""
    lines: list = []
    for sw in skills:
        lines += ([""] if lines else []) + _skill_arrays(sw, const) + [""] + _skill_function(sw, storage)
    return lines


def _skill_arrays(sw: SkillWeights, const: str) -> list:
    """One array per tensor, a matrix one row per line, in PyTorch's ``[out, in]`` layout."""
    p = f"SKILL_{sw.name}"
    lines = [f"/* skill {sw.name}: {sw.summary}; its policy's mean action, clipped to its bounds */"]
    lines.append(f"{const} {p}_MEAN[{sw.mean.size}] = {_c_list(sw.mean)};")
    lines.append(f"{const} {p}_STD[{sw.std.size}] = {_c_list(sw.std)};  /* {sw.STD_NOTE} */")
    for i, (w, b) in enumerate(sw.layers):
        lines.append(f"{const} {p}_W{i}[{w.size}] = {{  /* {w.shape[0]}x{w.shape[1]}, [out, in] */")
        lines += [f"    {', '.join(c_double(x) for x in row)}," for row in w]
        lines += ["};", f"{const} {p}_B{i}[{b.size}] = {_c_list(b)};"]
    return lines + [f"{const} {p}_LOW[{sw.low.size}] = {_c_list(sw.low)};", f"{const} {p}_HIGH[{sw.high.size}] = {_c_list(sw.high)};"]


def _skill_function(sw: SkillWeights, storage: str) -> list:
    """SkillNet.apply in C: normalise and clip the input, the layers (tanh between them),
    the last one's output clipped to the action bounds."""
    p, widths = f"SKILL_{sw.name}", sw.widths
    buffers = "".join(f", h{i}[{n}]" for i, n in enumerate(widths[1:-1]))
    lo, hi = c_double(-sw.clip), c_double(sw.clip)
    body = [
        f"double z[{widths[0]}]{buffers};",
        f"for (int i = 0; i < {widths[0]}; ++i) z[i] = btc_clip((x[i] - {p}_MEAN[i]) / {p}_STD[i], {lo}, {hi});",
    ]
    into = "z"
    for i, n in enumerate(widths[1:]):
        out = "out" if i == len(sw.layers) - 1 else f"h{i}"
        body.append(f"btc_layer({p}_W{i}, {p}_B{i}, {into}, {widths[i]}, {n}, {out});")
        if out != "out":
            body.append(f"for (int i = 0; i < {n}; ++i) {out}[i] = tanh({out}[i]);")
        into = out
    body.append(f"for (int i = 0; i < {widths[-1]}; ++i) out[i] = btc_clip(out[i], {p}_LOW[i], {p}_HIGH[i]);")
    return [f"{storage} void btc_skill_{sw.name}(const double *x, double *out)", "{", *("    " + line for line in body), "}"]


def _c_list(value) -> str:
    return "{" + ", ".join(c_double(x) for x in np.asarray(value).reshape(-1)) + "}"


def subscript_indices(e: ir.Subscript) -> list:
    """The flat (row-major) indices of a subscript's elements in its base."""
    rank = len(e.base.shape)
    items = tuple(i if isinstance(i, int) else slice(i[0], i[1]) for i in e.items) + (slice(None),) * (rank - len(e.items))
    return [int(i) for i in np.arange(size(e.base.shape)).reshape(e.base.shape)[items].reshape(-1)]


C_TYPES = {
    "uint8": "unsigned char",
    "int8": "signed char",
    "int16": "short",
    "uint16": "unsigned short",
    "int32": "int",
    "int64": "long long",
    "float32": "float",
    "float64": "double",
}


def obs_params(task) -> list:
    """The observation parameters of the generated functions: ``const float *obs_f`` for a
    Box; for a dictionary or tuple observation one per key or entry in the space's order,
    a Box part as a pointer to its elements (row-major, in the space's own dtype) and a
    Discrete part (or a Discrete observation) as an int.  Returns (declaration, key, C
    name, size or None for an int) tuples."""
    if not task.obs_fields:
        return [("const float *obs_f", None, "obs_f", size(task.obs_shape))]
    out: list = []
    for f in task.obs_fields:
        named = isinstance(f.key, str) and re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", f.key) and f.key not in C_KEYWORDS | CPP_KEYWORDS
        name = f.key if named else None
        if name is None or name in ("s", "obs", "ok", "action", "i"):
            name = f"obs_{len(out)}"
        if f.dtype == "discrete":
            out.append((f"int {name}", f.key, name, None))
            continue
        ctype = C_TYPES.get(f.dtype)
        if ctype is None:
            raise CompileError(None, f"observation part {obs_label(f.key)} has dtype {f.dtype}, which the C export cannot take")
        out.append((f"const {ctype} *{name}", f.key, name, f.size))
    return out


def obs_label(key: str | int | None) -> str:
    """How the documentation names a part of the observation."""
    return "obs" if key is None else f"obs[{key}]" if isinstance(key, int) else f'obs["{key}"]'


def obs_kind(task) -> str:
    """What the generated header says of how the observation is passed."""
    if keyed(task.obs_fields):
        return "a dictionary; its keys are passed one by one, in the space's order"
    if task.obs_fields[0].key is None:
        return "a Discrete space's integer"
    return "a tuple; its entries are passed one by one, in order"


def obs_fill(task, target: str, cast: str = "") -> list:
    """Statements that copy the observation parameters into ``target`` (a flat array),
    each value converted by ``cast`` (e.g. ``static_cast<float>``)."""
    lines, offset = [], 0
    for _, _, name, n in obs_params(task):
        if n is None:
            lines.append(f"{target}[{offset}] = {cast}({name});")
            offset += 1
        else:
            lines.append(f"for (int i = 0; i < {n}; ++i) {target}[{offset} + i] = {cast}({name}[i]);")
            offset += n
    return lines


class CWriter:
    """C statements for ops, history updates and the control skeleton.

    ``state`` prefixes state slots (``s->`` in C, nothing for C++ members); ``rename``
    maps variables to how they are read where they are not locals or file-scope
    constants (C++: the inputs live in the context); ``declare_features=False`` assigns
    history features to existing variables (C++ members) instead of declaring locals."""

    def __init__(self, low: Lowered, state: str, rename=None, declare_features: bool = True):
        self.low = low
        self.state = state
        self.rename = rename or {}
        self.declare_features = declare_features
        self.helpers: set = set()
        self.used: set = set()
        self.needs_ok = False

    # ---- operands
    def scalar(self, var: str) -> bool:
        return self.low.shapes[var] == ()

    def ref(self, var: str) -> str:
        self.used.add(var)
        if self.low.is_scalar_const(var):
            text = c_double(self.low.consts[var])
            return f"({text})" if text.startswith("-") else text
        return self.rename.get(var, var)

    def at(self, var: str, index: str) -> str:
        """Element ``index`` (flat) of a value, or the value itself for a real."""
        return self.ref(var) if self.scalar(var) else f"{self.ref(var)}[{index}]"

    def helper(self, name: str) -> str:
        self.helpers.add(name)
        if name in ("sigmoid", "relu", "clip"):
            self.helpers.add("max")
        if name == "clip":
            self.helpers.add("min")
        return f"btc_{name}"

    def const_decl(self, var: str) -> str:
        value = np.asarray(self.low.consts[var], dtype=np.float64)
        what = self.low.params.get(var)
        comment = f"  /* parameter {what[1]} of call site {what[0]} */" if what else ""
        if value.ndim == 0:
            return f"static const double {var} = {c_double(value)};{comment}"
        items = ", ".join(c_double(v) for v in value.reshape(-1))
        shape = "x".join(str(d) for d in value.shape)
        return f"static const double {var}[{value.size}] = {{{items}}};{comment or f'  /* {shape} */'}"

    # ---- statements
    def _loop(self, v: str, n: int, element) -> list:
        """``v`` (size n) from ``element(index)``; a real is one declaration."""
        if self.low.shapes[v] == ():
            return [f"double {v} = {element('0')};"]
        return [f"double {v}[{n}];", f"for (int i = 0; i < {n}; ++i) {v}[i] = {element('i')};"]

    def op(self, op) -> list:
        e, v, args = op.expr, op.var, op.args
        n = size(e.shape)
        if isinstance(e, ir.Neg):
            return self._loop(v, n, lambda i: f"-{self.at(args[0], i)}")
        if isinstance(e, ir.Index):
            return [f"double {v} = {self.ref(args[0])}[{e.index}];"]
        if isinstance(e, ir.Slice):
            return [f"const double *{v} = {self.ref(args[0])} + {e.start};"]
        if isinstance(e, ir.Reshape):  # row-major either way: the same elements
            return [f"const double *{v} = {self.ref(args[0])};"]
        if isinstance(e, ir.Subscript):
            flat = subscript_indices(e)
            if e.shape == ():
                return [f"double {v} = {self.ref(args[0])}[{flat[0]}];"]
            items = ", ".join(str(i) for i in flat)
            return [
                f"static const int {v}_at[{n}] = {{{items}}};",
                f"double {v}[{n}];",
                f"for (int i = 0; i < {n}; ++i) {v}[i] = {self.ref(args[0])}[{v}_at[i]];",
            ]
        if isinstance(e, ir.Stack):
            if e.items[0].shape == ():
                return [f"double {v}[{n}] = {{" + ", ".join(self.ref(a) for a in args) + "};"]
            k = size(e.items[0].shape)
            lines = [f"double {v}[{n}];", f"for (int j = 0; j < {k}; ++j) {{"]
            lines += [f"    {v}[{r * k} + j] = {self.ref(a)}[j];" for r, a in enumerate(args)]
            return lines + ["}"]
        if isinstance(e, ir.BinOp):
            if e.op == "@":
                return self._matmul(e, v, args)
            if e.op in ir.COMPARISONS:  # 1.0 or 0.0; NaN compares as in numpy (only != holds)
                return self._loop(v, n, lambda i: f"(double)({self.at(args[0], i)} {e.op} {self.at(args[1], i)})")
            return self._loop(v, n, lambda i: f"{self.at(args[0], i)} {e.op} {self.at(args[1], i)}")
        if isinstance(e, ir.Call):
            return self._call(e, v, args)
        if isinstance(e, ir.Skill):
            return self._skill(e, v, args[0])
        raise TypeError(f"no C for {type(e).__name__}")

    def _skill(self, e: ir.Skill, v: str, arg: str) -> list:
        """A call of the skill's function (:func:`skill_definitions`), which takes its input
        by pointer: a real is copied into a one-element array first."""
        self.helper("clip")
        self.helpers.add("layer")
        lines: list = []
        x = self.ref(arg)
        if e.arg.shape == ():
            lines.append(f"const double {v}_in[1] = {{{x}}};")
            x = f"{v}_in"
        return lines + [f"double {v}[{size(e.shape)}];", f"btc_skill_{e.name}({x}, {v});"]

    def _sum_of_products(self, v: str, a: str, b: str, n: int) -> list:
        """numpy's sum(a * b, -1) for two vectors: the products, then its pairwise sum."""
        self.helper("sum")
        return [
            f"double {v}_p[{n}];",
            f"for (int i = 0; i < {n}; ++i) {v}_p[i] = {self.ref(a)}[i] * {self.ref(b)}[i];",
        ]

    def _matmul(self, e: ir.BinOp, v: str, args) -> list:
        a, b = self.ref(args[0]), self.ref(args[1])
        sa, sb = e.lhs.shape, e.rhs.shape
        if len(sa) == 1 and len(sb) == 1:
            return self._sum_of_products(v, args[0], args[1], sa[0]) + [f"double {v} = btc_sum({v}_p, {sa[0]});"]
        if len(sa) == 2 and len(sb) == 1:
            m, k = sa
            return [
                f"double {v}[{m}];",
                f"for (int i = 0; i < {m}; ++i) {{",
                "    double acc = 0.0;",
                f"    for (int j = 0; j < {k}; ++j) acc += {a}[i * {k} + j] * {b}[j];",
                f"    {v}[i] = acc;",
                "}",
            ]
        if len(sa) == 1 and len(sb) == 2:
            k, p = sb
            return [
                f"double {v}[{p}];",
                f"for (int j = 0; j < {p}; ++j) {{",
                "    double acc = 0.0;",
                f"    for (int i = 0; i < {k}; ++i) acc += {a}[i] * {b}[i * {p} + j];",
                f"    {v}[j] = acc;",
                "}",
            ]
        m, k = sa
        p = sb[1]
        return [
            f"double {v}[{m * p}];",
            f"for (int i = 0; i < {m}; ++i) {{",
            f"    for (int j = 0; j < {p}; ++j) {{",
            "        double acc = 0.0;",
            f"        for (int l = 0; l < {k}; ++l) acc += {a}[i * {k} + l] * {b}[l * {p} + j];",
            f"        {v}[i * {p} + j] = acc;",
            "    }",
            "}",
        ]

    _LIBM = {"exp": "exp", "log": "log", "tanh": "tanh", "sin": "sin", "cos": "cos", "abs": "fabs", "sqrt": "sqrt"}

    def _call(self, e: ir.Call, v: str, args) -> list:
        fn, n = e.fn, size(e.shape)
        if fn in self._LIBM:
            return self._loop(v, n, lambda i: f"{self._LIBM[fn]}({self.at(args[0], i)})")
        if fn in ("sigmoid", "relu", "sign"):
            h = self.helper(fn)
            return self._loop(v, n, lambda i: f"{h}({self.at(args[0], i)})")
        if fn in ("atan2", "min", "max", "clip"):
            h = "atan2" if fn == "atan2" else self.helper(fn)
            return self._loop(v, n, lambda i: f"{h}(" + ", ".join(self.at(a, i) for a in args) + ")")
        k = size(e.args[0].shape)
        if fn in ir.REDUCTIONS:  # numpy's x != 0 (a NaN is nonzero), counted
            hit, miss = ("1.0", "0.0") if fn == "any" else ("0.0", "1.0")
            test = "!=" if fn == "any" else "=="
            return [
                f"double {v} = {miss};",
                f"for (int i = 0; i < {k}; ++i) if ({self.at(args[0], 'i')} {test} 0.0) {{ {v} = {hit}; break; }}",
            ]
        if fn == "dot":
            return self._sum_of_products(v, args[0], args[1], k) + [f"double {v} = btc_sum({v}_p, {k});"]
        if fn == "norm":
            return self._sum_of_products(v, args[0], args[0], k) + [f"double {v} = sqrt(btc_sum({v}_p, {k}));"]
        self.helper("sum")
        a = self.ref(args[0])
        if fn == "sum":
            return [f"double {v} = btc_sum({a}, {k});"]
        if fn == "mean":
            return [f"double {v} = btc_sum({a}, {k}) / {c_double(k)};"]
        if fn == "softmax":
            mx = self.helper("max")
            return [
                f"double {v}[{k}];",
                f"double {v}_max = {a}[0];",
                f"for (int i = 1; i < {k}; ++i) {v}_max = {mx}({v}_max, {a}[i]);",
                f"for (int i = 0; i < {k}; ++i) {v}[i] = exp({a}[i] - {v}_max);",
                f"double {v}_sum = btc_sum({v}, {k});",
                f"for (int i = 0; i < {k}; ++i) {v}[i] = {v}[i] / {v}_sum;",
            ]
        raise TypeError(f"no C for function {fn}")

    def history(self, f) -> list:
        """Advance one history feature (a NaN in the slot means no history yet)."""
        slot = f"{self.state}{f.state}"
        n = size(f.shape)
        operand = self.ref(f.operand)
        decl = "double " if self.declare_features else ""
        if f.shape == ():
            value, last = operand, f"{slot}[0]"
            if f.op == "integral":
                return [f"{last} = isnan({last}) ? {value} : {last} + {value};", f"{decl}{f.var} = {last};"]
            return [f"{decl}{f.var} = isnan({last}) ? {value} : {last};", f"{last} = {value};"]
        head = [f"double {f.var}[{n}];"] if self.declare_features else []
        if f.op == "integral":
            return head + [
                f"for (int i = 0; i < {n}; ++i) {{",
                f"    {slot}[i] = isnan({slot}[i]) ? {operand}[i] : {slot}[i] + {operand}[i];",
                f"    {f.var}[i] = {slot}[i];",
                "}",
            ]
        return head + [
            f"for (int i = 0; i < {n}; ++i) {{",
            f"    {f.var}[i] = isnan({slot}[i]) ? {operand}[i] : {slot}[i];",
            f"    {slot}[i] = {operand}[i];",
            "}",
        ]

    # ---- the control skeleton
    def tree(self, step, discrete: bool) -> list:
        """Statements that tick the skeleton: a condition sets ``ok``; an action ends the
        tick through ``finish(value)`` (a statement that returns)."""
        if step is None:
            return []
        if isinstance(step, Cond):
            self.needs_ok = True
            lines = [f"/* {step.label} */"]
            for op in step.ops:
                lines += self.op(op)
            return ["{"] + ["    " + line for line in lines + [f"ok = {self.ref(step.score)} >= 0.0;"]] + ["}"]
        if isinstance(step, Act):
            lines = [f"/* {step.label} */"]
            for op in step.ops:
                lines += self.op(op)
            lines += self.finish(step.value, discrete)
            return ["{"] + ["    " + line for line in lines] + ["}"]
        return [f"/* {step.kind} */"] + self._chain(step.kind, step.children, discrete)

    def _chain(self, kind: str, children: list, discrete: bool) -> list:
        lines = self.tree(children[0], discrete)
        if len(children) > 1:
            lines.append("if (ok) {" if kind == "seq" else "if (!ok) {")
            lines += ["    " + line for line in self._chain(kind, children[1:], discrete)]
            lines.append("}")
        return lines

    def finish(self, value: str, discrete: bool) -> list:
        if discrete:
            self.helpers.add("argmax")
            if self.low.task.action.env_actions:
                return [f"return btc_env_action[btc_argmax({self.ref(value)})];"]
            return [f"return btc_argmax({self.ref(value)});"]
        return [f"btc_emit({self.ref(value)}, action);", "return;"]
