"""The jinja2 templates under compiler/templates/, shipped as package data."""

from __future__ import annotations

import functools
from importlib.resources import files

import jinja2


@functools.cache
def _environment() -> jinja2.Environment:
    root = files("btc.compiler") / "templates"
    return jinja2.Environment(
        loader=jinja2.FunctionLoader(lambda name: (root / name).read_text(encoding="utf-8")),
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
    )


def render(template: str, **context) -> str:
    return _environment().get_template(template).render(**context)


def indent(lines, level: int, unit: str = "    ") -> str:
    """Lines joined, each indented ``level`` units (for code pasted into a template)."""
    return "\n".join((unit * level + line) if line else "" for line in lines)
