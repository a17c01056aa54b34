"""The .bt language's lark grammar, shipped as package data (``bt.lark``)."""

from importlib.resources import files


def source() -> str:
    return files(__name__).joinpath("bt.lark").read_text(encoding="utf-8")
