"""Source text, spans, and the one error type every user mistake is reported with."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Source:
    path: str
    text: str = field(repr=False)

    def line(self, number: int) -> str:
        lines = self.text.split("\n")
        if 1 <= number <= len(lines):
            return lines[number - 1].rstrip("\r")
        return ""

    def position(self, offset: int) -> tuple:
        """(line, column), both from 1, of a character offset."""
        before = self.text[:offset]
        line = before.count("\n") + 1
        col = offset - (before.rfind("\n") + 1) + 1
        return line, col


@dataclass(frozen=True)
class Span:
    """A region of a source, lines and columns counted from 1."""

    source: Source
    line: int
    col: int
    end_line: int
    end_col: int  # exclusive

    @staticmethod
    def at(source: Source, offset: int, length: int = 1) -> Span:
        line, col = source.position(offset)
        return Span(source, line, col, line, col + max(length, 1))


class CompileError(Exception):
    """A user mistake, with the place it was made.  ``str()`` gives the whole report:
    ``file:line:col: error: message``, the source line, and a caret under the span."""

    def __init__(self, span: Span | None, message: str, path: str | None = None):
        super().__init__(message)
        self.span = span
        self.message = message
        self.path = path

    @property
    def file(self) -> str | None:
        return self.span.source.path if self.span is not None else self.path

    @property
    def line(self) -> int | None:
        return self.span.line if self.span is not None else None

    @property
    def col(self) -> int | None:
        return self.span.col if self.span is not None else None

    def report(self) -> str:
        if self.span is None:
            return f"{self.path or 'btc'}: error: {self.message}"
        s = self.span
        text = "".join(c if c.isprintable() else "?" for c in s.source.line(s.line).expandtabs(1))
        width = (s.end_col - s.col) if s.end_line == s.line else len(text) - s.col + 1
        width = max(1, min(width, max(1, len(text) - s.col + 1)))
        caret = " " * (s.col - 1) + "^" + "~" * (width - 1)
        if len(text) > 200:  # keep the report readable for absurdly long lines
            start = max(0, s.col - 40)
            text = text[start : start + 120]
            caret = caret[start : start + 120]
        return f"{s.source.path}:{s.line}:{s.col}: error: {self.message}\n    {text}\n    {caret}"

    def __str__(self) -> str:
        return self.report()
