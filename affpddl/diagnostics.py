"""Positioned diagnostics: every fault in a user's file is reported as

    FILE:LINE:COL: error: message
        the source line
        ^~~~~

Errors are collected, not raised, so that one run reports every independent
fault.  `DiagnosticError` carries the collected diagnostics out of a pass that
cannot continue (a syntax error, a problem whose domain did not compile).
"""

from __future__ import annotations

import difflib
import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator


# Control characters and line separators, each shown as one space in a quoted source line.
_ONE_COLUMN = {c: " " for c in [*range(0x20), 0x7F, *range(0x80, 0xA0), 0x2028, 0x2029]}


@dataclass(frozen=True, slots=True, eq=False)
class Source:
    """A file's name, as the user gave it, and its text."""

    name: str
    text: str

    @classmethod
    def read(cls, path: str | Path) -> "Source":
        """Read `path` as UTF-8; a file that cannot be read is a `DiagnosticError`."""
        name = str(path)
        try:
            data = Path(path).read_bytes()
        except OSError as exc:
            raise DiagnosticError([Diagnostic.at_file(name, f"cannot read file: {exc.strerror}")]) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            before = data[: exc.start].decode("utf-8")
            src = cls(name, data.decode("utf-8", "replace"))  # the whole line is shown, up to and past the byte
            line = before.count("\n") + 1
            col = len(before) - (before.rfind("\n") + 1) + 1
            span = Span(src, line, col, line, col + 1)
            raise DiagnosticError(
                [Diagnostic(Severity.ERROR, span, f"invalid UTF-8 byte 0x{data[exc.start]:02x}")]
            ) from None
        return cls(name, text)

    def line_text(self, line: int) -> str:
        """Line `line` (from 1) as the parser counts lines: only '\\n' ends one (a '\\r' before it is dropped)."""
        lines = self.text.split("\n")
        return lines[line - 1].removesuffix("\r") if 0 < line <= len(lines) else ""


@dataclass(frozen=True, slots=True)
class Span:
    """A region of a source file; lines and columns count from 1, the end is exclusive."""

    source: Source = field(compare=False, repr=False)
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        return f"{self.source.name}:{self.line}:{self.column}"

    def to(self, other: "Span") -> "Span":
        """The span from the start of this one to the end of `other`."""
        return Span(self.source, self.line, self.column, other.end_line, other.end_column)


class Severity(enum.Enum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True, slots=True)
class Diagnostic:
    severity: Severity
    span: Span | None
    message: str
    file: str = ""

    @classmethod
    def at_file(cls, file: str, message: str, severity: Severity = Severity.ERROR) -> "Diagnostic":
        """A diagnostic about a whole file (unreadable, missing), with no position in it."""
        return cls(severity, None, message, file)

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def headline(self) -> str:
        """The first line: `FILE:LINE:COL: error: message`."""
        where = str(self.span) if self.span is not None else self.file
        return f"{where}: {self.severity.value}: {_printable(self.message)}"

    def render(self) -> str:
        """The headline, the offending source line and a caret under the fault."""
        if self.span is None:
            return self.headline()
        # One column per character, as the parser counts them: a tab or any other control
        # character (a form feed, a stray '\r', U+2028) is shown as one space.
        text = self.span.source.line_text(self.span.line).translate(_ONE_COLUMN)
        if not text.strip():
            return self.headline()
        start = self.span.column - 1
        end = self.span.end_column - 1 if self.span.end_line == self.span.line else len(text.rstrip())
        width = max(1, min(end, len(text)) - start)
        caret = " " * start + "^" + "~" * (width - 1)
        return f"{self.headline()}\n    {text}\n    {caret}"


def _printable(message: str) -> str:
    """The message with a control character quoted from the user's file written as an escape
    ('\\x0c'), so that the headline stays one line of plain text."""
    if message.isprintable():
        return message
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


class Diagnostics:
    """A collector of diagnostics, kept in the order they were found."""

    def __init__(self) -> None:
        self._items: list[Diagnostic] = []

    def error(self, span: Span, message: str) -> None:
        self._items.append(Diagnostic(Severity.ERROR, span, message))

    def warning(self, span: Span, message: str) -> None:
        self._items.append(Diagnostic(Severity.WARNING, span, message))

    def extend(self, items: Iterable[Diagnostic]) -> None:
        self._items.extend(items)

    def __iter__(self) -> Iterator[Diagnostic]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self._items if d.is_error]

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self._items)

    def sorted(self) -> list[Diagnostic]:
        """Errors and warnings file by file, in the order the files were first
        reported on, and by position within a file (stable for the same position)."""
        files: dict[str, int] = {}
        for d in self._items:
            files.setdefault(d.span.source.name if d.span else d.file, len(files))

        def key(d: Diagnostic) -> tuple:
            if d.span is None:
                return (files[d.file], 0, 0)
            return (files[d.span.source.name], d.span.line, d.span.column)

        return sorted(self._items, key=key)


class DiagnosticError(Exception):
    """Raised when a pass cannot go on; carries everything found so far."""

    def __init__(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.headline() for d in self.diagnostics))


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate a misspelt name is closest to (case-insensitive), or None when nothing is close."""
    pool = {c.lower(): c for c in candidates}
    close = difflib.get_close_matches(name.lower(), list(pool), n=1, cutoff=0.6)
    return pool[close[0]] if close else None


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """A '; did you mean X?' suffix for a misspelt name, or '' when nothing is close."""
    match = closest(name, candidates)
    return f"; did you mean '{match}'?" if match else ""
