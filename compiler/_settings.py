"""The ``synth`` block → a checked :class:`~btc.runtime.train.config.SynthConfig`.

The settings themselves (type, default, range, doc) live in the config; this module
reads the block's AST (each value a constant expression, as a ``const``'s) and turns a
:class:`SettingError` into a located error."""

from __future__ import annotations

from btc.runtime.train.config import Extract, SettingError, SynthConfig, check_setting, spec

from . import ast
from ._exprs import constant
from ._source import CompileError


def check_synth(block: ast.SynthBlock | None) -> SynthConfig:
    if block is None:
        return SynthConfig()
    values: dict = {}
    for item in block.settings:
        name = item.name.id
        try:
            s = spec(name)
        except SettingError as e:
            raise CompileError(item.name.span, e.message) from None
        if name in values:
            raise CompileError(item.name.span, f"synth setting '{name}' is set twice")
        if s.type is Extract:
            values[name] = check_extract(item.value)
            continue
        value = constant(item.value, f"synth setting '{name}'")
        if value.shape != ():
            raise CompileError(item.value.span, f"synth setting '{name}' takes a number")
        try:
            values[name] = check_setting(name, float(value))
        except SettingError as e:
            raise CompileError(item.value.span, e.message) from None
    return SynthConfig(**values)


def setting_spans(block: ast.SynthBlock | None) -> dict:
    """Where each setting of the synth block is written: name -> the span of its value."""
    return {} if block is None else {item.name.id: item.value.span for item in block.settings}


def check_extract(node) -> Extract:
    if not isinstance(node, ast.Call) or node.func.id not in ("fallback", "greedy"):
        raise CompileError(node.span, "extract takes fallback(threshold = 0.1) or greedy()")
    if node.args:
        raise CompileError(node.args[0].span, f"{node.func.id}() takes keyword arguments only")
    if node.func.id == "greedy":
        if node.keywords:
            raise CompileError(node.keywords[0].span, "greedy() takes no arguments")
        return Extract("greedy")
    values: dict = {}
    spans: dict = {}
    for kw in node.keywords:
        if kw.name.id == "threshold":
            values["threshold"] = float(constant(kw.value, "threshold"))
        elif kw.name.id == "order":
            values["order"] = kw.value.id if isinstance(kw.value, ast.Name) else ""  # not a name: Extract refuses it
        else:
            raise CompileError(kw.name.span, f"fallback() has no option '{kw.name.id}'; it has threshold and order")
        spans[kw.name.id] = kw.value.span
    try:
        return Extract("fallback", **values)
    except SettingError as e:  # Extract's own checks, located at the value
        raise CompileError(spans[e.name], e.message) from None
