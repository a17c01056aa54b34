"""Source text, spans, and the one error type every user mistake is reported with."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cached_property

# A line ends with LF, CRLF or a bare CR (old Mac files): all three count as one line break.
LINE_BREAK = re.compile(r"\r\n|\r|\n")


def normalize_newlines(text: str) -> str:
    """``text`` with every CRLF and bare CR made an LF, so that lines, columns and the
    lexer's line counting agree whatever the file's line endings."""
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


@dataclass(frozen=True)
class Source:
    """A file's text.  The parser gives it LF line endings only (:func:`normalize_newlines`);
    ``line`` and ``position`` count CRLF and CR as line breaks too, for any other text."""

    path: str
    text: str = field(repr=False)

    @cached_property
    def lines(self) -> list:
        """The text's lines, split once: a file of 8,000 constants asked for them 8,000 times."""
        return LINE_BREAK.split(self.text)

    def line(self, number: int) -> str:
        if 1 <= number <= len(self.lines):
            return self.lines[number - 1]
        return ""

    def position(self, offset: int) -> tuple:
        """(line, column), both from 1, of a character offset."""
        before = self.text[:offset]
        if "\r" not in before:
            line = before.count("\n") + 1
            col = offset - (before.rfind("\n") + 1) + 1
            return line, col
        breaks = list(LINE_BREAK.finditer(before))
        start = breaks[-1].end() if breaks else 0
        if before.endswith("\r") and self.text[offset : offset + 1] == "\n":  # inside a CRLF: the line's end
            breaks, start = breaks[:-1], (breaks[-2].end() if len(breaks) > 1 else 0)
        return len(breaks) + 1, offset - start + 1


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
        return located_report(self.span, "error", self.message, self.path)

    def __str__(self) -> str:
        return self.report()


def located_report(span: Span | None, kind: str, message: str, path: str | None = None) -> str:
    """``file:line:col: KIND: message``, the source line and a caret under the span (or
    ``file: KIND: message`` without a span): the one format of errors and warnings."""
    if span is None:
        return f"{path or 'btc'}: {kind}: {message}"
    s = span
    text = "".join(c if c.isprintable() else "?" for c in s.source.line(s.line).expandtabs(1))
    width = (s.end_col - s.col) if s.end_line == s.line else len(text) - s.col + 1
    width = max(1, min(width, max(1, len(text) - s.col + 1)))
    caret = " " * (s.col - 1) + "^" + "~" * (width - 1)
    if len(text) > 200:  # keep the report readable for absurdly long lines
        start = max(0, s.col - 40)
        text = text[start : start + 120]
        caret = caret[start : start + 120]
    return f"{s.source.path}:{s.line}:{s.col}: {kind}: {message}\n    {text}\n    {caret}"


def slice_text(source: Source, span: Span) -> str:
    lines = source.lines
    if span.line == span.end_line:
        return lines[span.line - 1][span.col - 1 : span.end_col - 1]
    out = [lines[span.line - 1][span.col - 1 :]]
    out += lines[span.line : span.end_line - 1]
    out.append(lines[span.end_line - 1][: span.end_col - 1])
    return "\n".join(l.rstrip("\r") for l in out)


@dataclass(frozen=True)
class CompileWarning:
    """A setting or grammar that is legal but almost surely a mistake.  Reported like a
    :class:`CompileError` (``file:line:col: warning: …``, the line, a caret); it changes
    nothing, and the exit status stays what it would be."""

    span: Span | None
    message: str
    path: str | None = None

    def report(self) -> str:
        return located_report(self.span, "warning", self.message, self.path)

    def __str__(self) -> str:
        return self.report()
