"""Where each key and value of a TOML file starts: (line, column), both from 1.

Python's `tomllib` parses TOML but keeps no positions; a grid's errors must say `FILE:LINE:COL`.  `locate`
scans the text once (after `tomllib` has accepted it, so the text is known to be valid TOML) and maps every
key path to the position of its key and of its value:

    ("grid", "seeds")          -> the `seeds` key in [grid]
    ("family", 2, "length")    -> the `length` key of the third [[family]]
    ("family", 2, "length", "min")  -> `min` inside an inline table
    ("grid", "seeds", 1)       -> the second element of the `seeds` array

A table header's own path maps to the header.  Dotted keys are split into their parts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Pos = tuple[int, int]


@dataclass
class Positions:
    keys: dict[tuple, Pos] = field(default_factory=dict)
    values: dict[tuple, Pos] = field(default_factory=dict)

    def key(self, path: tuple) -> Pos:
        """The position of the key at `path`, or of the nearest enclosing one that is known."""
        return _nearest(self.keys, path)

    def value(self, path: tuple) -> Pos:
        """The position of the value at `path` (falling back to its key, then to the enclosing ones)."""
        if path in self.values:
            return self.values[path]
        return _nearest(self.keys, path)


def _nearest(table: dict[tuple, Pos], path: tuple) -> Pos:
    for n in range(len(path), 0, -1):
        if path[:n] in table:
            return table[path[:n]]
    return (1, 1)


class _Scanner:
    def __init__(self, text: str) -> None:
        self.s = text
        self.i = 0
        self.pos = Positions()
        self.counts: dict[tuple, int] = {}

    # ------------------------------------------------------------------ positions --
    def where(self, i: int | None = None) -> Pos:
        i = self.i if i is None else i
        line = self.s.count("\n", 0, i) + 1
        return line, i - (self.s.rfind("\n", 0, i) + 1) + 1

    def peek(self, n: int = 1) -> str:
        return self.s[self.i:self.i + n]

    def skip(self, newlines: bool) -> None:
        while self.i < len(self.s):
            c = self.s[self.i]
            if c in " \t\r" or (newlines and c == "\n"):
                self.i += 1
            elif c == "#":
                end = self.s.find("\n", self.i)
                self.i = len(self.s) if end < 0 else end
            else:
                return

    # ---------------------------------------------------------------------- parts --
    def key_path(self) -> list[tuple[str, Pos]]:
        parts = []
        while True:
            self.skip(False)
            start = self.where()
            if self.peek() in "\"'":
                parts.append((self.string(), start))
            else:
                j = self.i
                while self.i < len(self.s) and (self.s[self.i].isalnum() or self.s[self.i] in "_-"):
                    self.i += 1
                parts.append((self.s[j:self.i], start))
            self.skip(False)
            if self.peek() != ".":
                return parts
            self.i += 1

    def string(self) -> str:
        q = self.peek()
        if self.peek(3) == q * 3:
            end = self.s.find(q * 3, self.i + 3)
            while self.s[end + 3:end + 4] == q:  # up to two quotes may close a multi-line string
                end += 1
            text, self.i = self.s[self.i + 3:end], end + 3
            return text
        j = self.i + 1
        while self.s[j] != q:
            j += 2 if (q == '"' and self.s[j] == "\\") else 1
        text, self.i = self.s[self.i + 1:j], j + 1
        return text

    def value(self, path: tuple) -> None:
        self.skip(False)
        self.pos.values[path] = self.where()
        c = self.peek()
        if c in "\"'":
            self.string()
        elif c == "[":
            self.i += 1
            k = 0
            while True:
                self.skip(True)
                if self.peek() == "]":
                    self.i += 1
                    return
                self.value(path + (k,))
                k += 1
                self.skip(True)
                if self.peek() == ",":
                    self.i += 1
        elif c == "{":
            self.i += 1
            while True:
                self.skip(False)
                if self.peek() == "}":
                    self.i += 1
                    return
                self.assignment(path)
                self.skip(False)
                if self.peek() == ",":
                    self.i += 1
        else:
            while self.i < len(self.s) and self.s[self.i] not in ",]}\n#":
                self.i += 1

    def assignment(self, table: tuple) -> None:
        parts = self.key_path()
        path = table
        for name, at in parts:
            path = path + (name,)
            self.pos.keys.setdefault(path, at)
        self.skip(False)
        self.i += 1  # '='
        self.value(path)

    def document(self) -> Positions:
        table: tuple = ()
        while True:
            self.skip(True)
            if self.i >= len(self.s):
                return self.pos
            if self.peek(2) == "[[":
                self.i += 2
                parts = self.key_path()
                name = tuple(p for p, _ in parts)
                k = self.counts.get(name, 0)
                self.counts[name] = k + 1
                table = name + (k,)
                self.pos.keys.setdefault(name, parts[0][1])
                self.pos.keys[table] = parts[0][1]
                self.i += 2
            elif self.peek() == "[":
                self.i += 1
                parts = self.key_path()
                table = tuple(p for p, _ in parts)
                self.pos.keys.setdefault(table, parts[0][1])
                self.i += 1
            else:
                self.assignment(table)


def locate(text: str) -> Positions:
    """The positions of every key and value of a valid TOML text (see the module's docstring)."""
    return _Scanner(text).document()
