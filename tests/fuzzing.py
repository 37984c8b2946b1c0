"""A grammar-aware mutation fuzzer for the front end, shared by tests/test_fuzz.py and bench/fuzz.py.

A case takes a real (domain, problem) pair, mutates one of the two files with one to three
mutations over its tokens and parenthesised forms, writes the files to a fresh folder and reads
them with `affpddl.frontend.load` in-process (and, for a sample, `affpddl check` through click's
CliRunner).  It passes when

- the files load, or
- `load` raises `DiagnosticError` holding at least one error, and every diagnostic has a position
  FILE:LINE:COL inside one of the two files (the line exists, the column is at most one past its
  end); and the command exits 2 with every headline on stderr reading `FILE:LINE:COL: error: ...`
  (or `warning:`) for one of the files, the source line under it being that line of the file.

Anything else is a failure: an uncaught exception, exit 70, a diagnostic with no or a wrong
position.  `Case.describe()` says which mutations made the case, to reproduce it by hand.

Mutations (see MUTATIONS): delete, duplicate and swap tokens and whole forms; change a name (to
another name of the file, a new name, a keyword), a number (0, negative, huge, nan, inf, not a
number); change the nesting (unwrap a form, wrap it in one or hundreds of extra pairs, drop or add
a parenthesis); a stray character, an invalid UTF-8 byte, a truncated file.

Inputs: the project's own domains/*.pddl and problems/*.pddl (each problem paired with the domain
it names) and every domain and problem of the IPC corpus, read in place (`ipc_pairs`).
"""

from __future__ import annotations

import os
import random
import re
import shutil
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

ROOT = Path(__file__).resolve().parents[1]

# --------------------------------------------------------------------------------------- inputs --


@dataclass(frozen=True)
class Pair:
    """A domain and one of its problems (or None: the domain is checked alone)."""

    domain: Path
    problem: Path | None

    @property
    def label(self) -> str:
        def short(p: Path) -> str:
            try:
                return str(p.relative_to(ROOT))
            except ValueError:
                return f"{p.parent.name}/{p.name}"

        return short(self.domain) + (f" + {short(self.problem)}" if self.problem else "")


_DOMAIN_NAME = re.compile(r"\(\s*define\s*\(\s*domain\s+([^\s()]+)", re.IGNORECASE)
_PROBLEM_DOMAIN = re.compile(r"\(\s*:domain\s+([^\s()]+)", re.IGNORECASE)


def project_pairs(root: Path = ROOT) -> list[Pair]:
    """Each of the project's problems with the domain it names, and each domain alone."""
    domains: dict[str, Path] = {}
    for path in sorted((root / "domains").glob("*.pddl")):
        found = _DOMAIN_NAME.search(path.read_text(encoding="utf-8"))
        if found:
            domains[found.group(1).lower()] = path
    pairs = [Pair(path, None) for path in domains.values()]
    for path in sorted((root / "problems").glob("*.pddl")):
        found = _PROBLEM_DOMAIN.search(path.read_text(encoding="utf-8"))
        if found and found.group(1).lower() in domains:
            pairs.append(Pair(domains[found.group(1).lower()], path))
    return pairs


def ipc_dir() -> Path:
    """$AFFPDDL_IPC, or ../shared/benchmarks/ipc beside the checkout (read in place, never copied)."""
    env = os.environ.get("AFFPDDL_IPC")
    return Path(env) if env else ROOT.parent / "shared" / "benchmarks" / "ipc"


def ipc_pairs(root: Path | None = None) -> list[Pair]:
    """Every (domain, problem) pair of the corpus, and each domain alone; [] when it is absent."""
    root = ipc_dir() if root is None else root
    if not root.is_dir():
        return []
    pairs: list[Pair] = []
    for folder in sorted(p for p in root.iterdir() if (p / "domain.pddl").is_file()):
        domain = folder / "domain.pddl"
        pairs.append(Pair(domain, None))
        pairs.extend(Pair(domain, p) for p in sorted(folder.glob("*.pddl")) if p.name != "domain.pddl")
    return pairs


# ------------------------------------------------------------------------------------- tokens --

_TOKEN = re.compile(r'(?P<trivia>\s+|;[^\n]*)|(?P<string>"[^"\n]*")|(?P<lpar>\()|(?P<rpar>\))|(?P<word>[^\s()";]+|")')
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


@dataclass(frozen=True, slots=True)
class Token:
    kind: str  # "(" ")" name variable keyword number string
    text: str
    start: int
    end: int


def tokens(text: str) -> list[Token]:
    out = []
    for match in _TOKEN.finditer(text):
        kind = match.lastgroup
        if kind == "trivia":
            continue
        word = match.group()
        if kind == "lpar":
            kind = "("
        elif kind == "rpar":
            kind = ")"
        elif kind == "word":
            if word.startswith("?"):
                kind = "variable"
            elif word.startswith(":"):
                kind = "keyword"
            elif _NUMBER.fullmatch(word):
                kind = "number"
            else:
                kind = "name"
        out.append(Token(kind, word, match.start(), match.end()))
    return out


def forms(toks: list[Token]) -> list[tuple[int, int, int]]:
    """Balanced parenthesised forms as (index of '(', index of ')', depth), in order of their '('."""
    stack: list[int] = []
    out = []
    for i, t in enumerate(toks):
        if t.kind == "(":
            stack.append(i)
        elif t.kind == ")" and stack:
            j = stack.pop()
            out.append((j, i, len(stack)))
    out.sort()
    return out


def where(text: str, offset: int) -> str:
    """LINE:COL of an offset, as the diagnostics count them."""
    line = text.count("\n", 0, offset) + 1
    return f"{line}:{offset - (text.rfind(chr(10), 0, offset) + 1) + 1}"


def _clip(s: str, n: int = 40) -> str:
    s = " ".join(s.split())
    return repr(s if len(s) <= n else s[: n - 3] + "...")


# ---------------------------------------------------------------------------------- mutations --

KEYWORDS = (
    "define", "domain", "problem", "and", "or", "not", "imply", "exists", "forall", "when", "either",
    "increase", "decrease", "assign", "preference", "at", "over", "-", "=", "object", "number", "true", "false",
    "minimize", "maximize", "total-cost", "total-time", "equality", "existence", "affinh", "unknown",
    ":requirements", ":types", ":constants", ":predicates", ":functions", ":properties", ":relations",
    ":attachments", ":action", ":parameters", ":precondition", ":effect", ":semantics", ":static", ":dynamic",
    ":subtype-of", ":domain", ":objects", ":init", ":goal", ":metric", ":scene", ":derived", ":durative-action",
    ":constraints", ":strips", ":typing", ":adl", ":action-costs", ":fluents",
    "robot", "body", "obstacle", "region", "box", "cylinder", "sphere", "capsule", "mesh", "compound", "part",
    ":model", ":urdf", ":base", ":joints", ":arm", ":end-effector", ":shape", ":pose", ":mass", ":scale",
    "fetch", '"python:os:system"', '"nope.stl"', '""', '"python:"',
)
NUMBERS = (
    "0", "-0", "0.0", "-1", "-0.5", "1", "2", "1e999", "-1e999", "1e308", "1e-400", "9" * 40, "-" + "9" * 400,
    "nan", "inf", "-inf", "NaN", "+3", "1.", ".5", "1e", "1.2.3", "--1", "0x10", "1_000", "abc", "?n", ":n",
    '"7"', "()", "(1 2)",
)
CHARS = ('"', "\t", "\r", "\x0c", "\x0b", "\x00", "\u00e9", "\u2028", "\x85", "@", "<", ">", "#", "\\", "|", "{",
         "\ufeff", "\U0001f600", "\udcff")  # \udcff: written as the invalid UTF-8 byte 0xff
WRAPPERS = ("(", "(and ", "(not ", "(or ", "(when ", "(either ", "(forall (?z) ", "(:goal ")

Edit = tuple[int, int, str]  # replace text[start:end] by the string


@dataclass
class Mutation:
    name: str
    run: Callable[[random.Random, str, list[Token]], tuple[list[Edit], str] | None]
    weight: float = 1.0


def _apply(text: str, edits: list[Edit]) -> str:
    for start, end, new in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
        text = text[:start] + new + text[end:]
    return text


def _pick(rng: random.Random, toks: list[Token], kinds: Iterable[str] | None = None) -> Token | None:
    pool = toks if kinds is None else [t for t in toks if t.kind in kinds]
    return rng.choice(pool) if pool else None


def _pick_form(rng: random.Random, toks: list[Token], fs=None) -> tuple[int, int, int] | None:
    fs = forms(toks) if fs is None else fs
    if not fs:
        return None
    if rng.random() < 0.5:
        return rng.choice(fs)
    depth = rng.choice(sorted({d for _, _, d in fs}))  # all depths alike: sections as often as atoms
    return rng.choice([f for f in fs if f[2] == depth])


def _span_of(toks, form) -> tuple[int, int]:
    return toks[form[0]].start, toks[form[1]].end


def m_token_delete(rng, text, toks):
    t = _pick(rng, toks)
    return t and ([(t.start, t.end, "")], f"delete token {_clip(t.text)} at {where(text, t.start)}")


def m_token_duplicate(rng, text, toks):
    t = _pick(rng, toks)
    return t and ([(t.end, t.end, " " + t.text)], f"duplicate token {_clip(t.text)} at {where(text, t.start)}")


def m_token_swap(rng, text, toks):
    if len(toks) < 2:
        return None
    r = rng.random()
    i = rng.randrange(len(toks) - 1)
    if r < 0.4:  # neighbours
        j = i + 1
    elif r < 0.7:  # two of the same kind: the syntax may survive
        j = rng.choice([k for k, t in enumerate(toks) if t.kind == toks[i].kind])
    else:
        j = rng.randrange(len(toks))
    a, b = toks[min(i, j)], toks[max(i, j)]
    if a is b or a.text == b.text:
        return None
    edits = [(a.start, a.end, b.text), (b.start, b.end, a.text)]
    return edits, f"swap tokens {_clip(a.text)} at {where(text, a.start)} and {_clip(b.text)} at {where(text, b.start)}"


def m_form_delete(rng, text, toks):
    f = _pick_form(rng, toks)
    if f is None:
        return None
    s, e = _span_of(toks, f)
    return [(s, e, "")], f"delete form {_clip(text[s:e])} at {where(text, s)}"


def m_form_duplicate(rng, text, toks):
    f = _pick_form(rng, toks)
    if f is None:
        return None
    s, e = _span_of(toks, f)
    return [(e, e, " " + text[s:e])], f"duplicate form {_clip(text[s:e])} at {where(text, s)}"


def m_form_swap(rng, text, toks):
    fs = forms(toks)
    for _ in range(8):
        a, b = _pick_form(rng, toks, fs), _pick_form(rng, toks, fs)
        if a is None or b is None:
            return None
        (sa, ea), (sb, eb) = sorted([_span_of(toks, a), _span_of(toks, b)])
        if ea <= sb:  # disjoint
            return ([(sa, ea, text[sb:eb]), (sb, eb, text[sa:ea])],
                    f"swap forms {_clip(text[sa:ea])} at {where(text, sa)} and {_clip(text[sb:eb])} at {where(text, sb)}")
    return None


def m_name_change(rng, text, toks):
    t = _pick(rng, toks, ("name", "variable", "keyword"))
    if t is None:
        return None
    r = rng.random()
    if r < 0.5:  # another name of the file, mostly of the same kind
        other = _pick(rng, toks, (t.kind,) if rng.random() < 0.7 else ("name", "variable", "keyword"))
        new = other.text if other else "x"
        how = "another name of the file"
    elif r < 0.75:
        new = rng.choice(("zz-new", "Q", "_", "a" * 300, t.text.upper(), t.text + "-2", "?" + t.text.lstrip("?:"),
                          ":" + t.text.lstrip("?:"), t.text.lstrip("?:") or "x", "?", ":", "-", "é", "x?y"))
        how = "a new name"
    else:
        new = rng.choice(KEYWORDS)
        how = "a keyword"
    if new == t.text:
        return None
    return [(t.start, t.end, new)], f"rename {_clip(t.text)} at {where(text, t.start)} to {how} {_clip(new)}"


def m_number_change(rng, text, toks):
    t = _pick(rng, toks, ("number",)) if rng.random() < 0.8 else None
    t = t or _pick(rng, toks, ("name", "variable", "number", "string"))
    if t is None:
        return None
    new = rng.choice(NUMBERS)
    if new == t.text:
        return None
    return [(t.start, t.end, new)], f"change {_clip(t.text)} at {where(text, t.start)} to {_clip(new)}"


def m_unwrap(rng, text, toks):
    f = _pick_form(rng, toks)
    if f is None:
        return None
    a, b = toks[f[0]], toks[f[1]]
    return [(a.start, a.end, ""), (b.start, b.end, "")], f"unwrap form {_clip(text[a.start:b.end])} at {where(text, a.start)}"


def m_wrap(rng, text, toks):
    f = _pick_form(rng, toks) if rng.random() < 0.8 else None
    if f is None:
        t = _pick(rng, toks)
        if t is None:
            return None
        s, e = t.start, t.end
    else:
        s, e = _span_of(toks, f)
    opener = rng.choice(WRAPPERS)
    return [(s, s, opener), (e, e, ")")], f"wrap {_clip(text[s:e])} at {where(text, s)} in {opener!r}...')'"


def m_deep_nesting(rng, text, toks):
    f = _pick_form(rng, toks)
    if f is None:
        return None
    s, e = _span_of(toks, f)
    n = rng.choice((40, 400, 4000))
    opener = rng.choice(WRAPPERS[:4])
    return [(s, s, opener * n), (e, e, ")" * n)], f"nest {_clip(text[s:e])} at {where(text, s)} in {n} x {opener!r}"


def m_drop_paren(rng, text, toks):
    kind = ")" if rng.random() < 0.6 else "("
    t = _pick(rng, toks, (kind,))
    return t and ([(t.start, t.end, "")], f"drop the {kind!r} at {where(text, t.start)}")


def m_add_paren(rng, text, toks):
    t = _pick(rng, toks)
    if t is None:
        return None
    p = rng.choice("()")
    at = t.start if rng.random() < 0.5 else t.end
    return [(at, at, p)], f"insert {p!r} at {where(text, at)}"


def m_char(rng, text, toks):
    at = rng.randrange(len(text) + 1)
    c = rng.choice(CHARS)
    return [(at, at, c)], f"insert character {c!r} at {where(text, at)}"


def m_truncate(rng, text, toks):
    if not text:
        return None
    at = rng.randrange(len(text))
    return [(at, len(text), "")], f"truncate at {where(text, at)}"


MUTATIONS = (
    Mutation("token-delete", m_token_delete, 1.0),
    Mutation("token-duplicate", m_token_duplicate, 0.8),
    Mutation("token-swap", m_token_swap, 0.8),
    Mutation("form-delete", m_form_delete, 1.0),
    Mutation("form-duplicate", m_form_duplicate, 0.8),
    Mutation("form-swap", m_form_swap, 0.8),
    Mutation("name", m_name_change, 1.5),
    Mutation("number", m_number_change, 1.0),
    Mutation("unwrap", m_unwrap, 0.8),
    Mutation("wrap", m_wrap, 0.8),
    Mutation("deep-nesting", m_deep_nesting, 0.5),
    Mutation("drop-paren", m_drop_paren, 0.6),
    Mutation("add-paren", m_add_paren, 0.4),
    Mutation("char", m_char, 0.6),
    Mutation("truncate", m_truncate, 0.2),
)


# ---------------------------------------------------------------------------------------- cases --


@dataclass
class Case:
    index: int
    pair: Pair
    target: str  # "domain" or "problem": the file mutated
    texts: dict[str, str]  # "domain"/"problem" -> the (mutated) text
    mutations: list[tuple[str, str]] = field(default_factory=list)  # (kind, what)

    def describe(self) -> str:
        path = self.pair.domain if self.target == "domain" else self.pair.problem
        steps = "; ".join(what for _, what in self.mutations) or "no mutation"
        return f"case {self.index}: {self.pair.label}: in {path.name}: {steps}"


_text_cache: dict[Path, str] = {}


def _read(path: Path) -> str:
    text = _text_cache.get(path)
    if text is None:
        text = _text_cache[path] = path.read_text(encoding="utf-8")
    return text


def make_case(pairs: list[Pair], seed: int, index: int) -> Case:
    """Case `index` of the sequence for `seed`: the same case every time (whatever came before)."""
    rng = random.Random(f"affpddl-fuzz:{seed}:{index}")
    pair = rng.choice(pairs)
    texts = {"domain": _read(pair.domain)}
    if pair.problem is not None:
        texts["problem"] = _read(pair.problem)
    target = "problem" if pair.problem is not None and rng.random() < 0.5 else "domain"
    case = Case(index, pair, target, texts)
    n = rng.choices((1, 2, 3), weights=(60, 25, 15))[0]
    weights = [m.weight for m in MUTATIONS]
    text = texts[target]
    tries = 0
    while len(case.mutations) < n and tries < 20:
        tries += 1
        mutation = rng.choices(MUTATIONS, weights=weights)[0]
        done = mutation.run(rng, text, tokens(text))
        if not done:
            continue
        edits, what = done
        text = _apply(text, edits)
        case.mutations.append((mutation.name, what))
    texts[target] = text
    return case


# -------------------------------------------------------------------------------------- running --


@dataclass
class Outcome:
    case: Case
    status: str  # "loaded", "rejected" or "failed"
    detail: str = ""  # the first error (rejected) or what went wrong (failed)
    seconds: float = 0.0
    cli: bool = False

    @property
    def ok(self) -> bool:
        return self.status != "failed"

    def report(self) -> str:
        return f"{self.case.describe()}\n    -> {self.detail}"


HEADLINE = re.compile(r"(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): (?P<severity>error|warning): ")


def _lines(text: str) -> list[str]:
    """The lines of a file as the diagnostics count them: split at '\\n' only."""
    return text.split("\n")


def position_faults(diagnostics, files: dict[str, str]) -> list[str]:
    """What is wrong with the positions of `diagnostics` (file name -> text): [] when all are right."""
    faults = []
    for d in diagnostics:
        span = d.span
        if span is None:
            faults.append(f"no position: {d.headline()}")
            continue
        name = span.source.name
        if name not in files:
            faults.append(f"in a file that is not one of the inputs ({name}): {d.headline()}")
            continue
        lines = _lines(files[name])
        if not 1 <= span.line <= len(lines):
            faults.append(f"line {span.line} is outside the file ({len(lines)} lines): {d.headline()}")
            continue
        if not 1 <= span.column <= len(lines[span.line - 1]) + 1:
            faults.append(f"column {span.column} is outside line {span.line} "
                          f"({len(lines[span.line - 1])} characters): {d.headline()}")
            continue
        if (span.end_line, span.end_column) < (span.line, span.column) or span.end_line > len(lines):
            faults.append(f"the span ends at {span.end_line}:{span.end_column}, before it starts "
                          f"or outside the file: {d.headline()}")
    return faults


def cli_faults(result, files: dict[str, str], loaded: bool) -> list[str]:
    """What is wrong with the output of `affpddl check` on the case: [] when all is right."""
    faults = []
    want = 0 if loaded else 2
    if result.exit_code != want:
        tail = (result.stderr or "").strip().splitlines()[-1:] or [repr(result.exception)]
        faults.append(f"exit {result.exit_code}, expected {want}: {tail[0]}")
        return faults
    if "Traceback" in result.output:
        faults.append("a traceback in the output")
    lines = result.stderr.splitlines()
    for k, line in enumerate(lines):
        if line.startswith("    ") or re.fullmatch(r"\d+ errors", line):
            continue
        head = HEADLINE.match(line)
        if head is None or head["file"] not in files:
            faults.append(f"stderr line is not FILE:LINE:COL: error|warning: ...: {line!r}")
            continue
        source = _lines(files[head["file"]])
        n = int(head["line"])
        if not 1 <= n <= len(source):
            faults.append(f"line {n} outside the file: {line!r}")
            continue
        shown = source[n - 1].removesuffix("\r")
        if k + 1 < len(lines) and lines[k + 1].startswith("    ") and not lines[k + 1].strip().startswith("^"):
            if lines[k + 1][4:] != _printable(shown):
                faults.append(f"the line shown under {line!r} is {lines[k + 1][4:]!r}, not line {n} of the file "
                              f"{_printable(shown)!r}")
            elif k + 2 < len(lines):
                caret = re.fullmatch(r"    ( *)\^~*", lines[k + 2])
                if caret is None or len(caret.group(1)) != int(head["col"]) - 1:
                    faults.append(f"no caret under column {head['col']} of {line!r}: {lines[k + 2]!r}")
    return faults


def _printable(line: str) -> str:
    """A source line as the diagnostics show it (tabs and other control characters one column each)."""
    return "".join(" " if (ord(c) < 0x20 or 0x7F <= ord(c) < 0xA0 or c in "\u2028\u2029") else c for c in line)


class Runner:
    """Runs cases in a temporary folder of its own (removed by `close`)."""

    def __init__(self, cli_every: int = 5, keep: Path | None = None) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="affpddl-fuzz-"))
        self.cli_every = cli_every
        self.keep = keep  # where failing cases are written, if anywhere

    def close(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> "Runner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def write(self, case: Case, folder: Path) -> dict[str, Path]:
        folder.mkdir(parents=True)
        paths = {"domain": folder / case.pair.domain.name}
        if case.pair.problem is not None:
            name = case.pair.problem.name
            if name == case.pair.domain.name:
                name = "problem-" + name
            paths["problem"] = folder / name
            # Files a scene names (meshes, URDFs) are relative to the problem's folder: link them.
            for entry in sorted(case.pair.problem.parent.iterdir()):
                if entry.suffix != ".pddl" and entry.name != "MANIFEST" and not (folder / entry.name).exists():
                    (folder / entry.name).symlink_to(entry.resolve())
        for key, path in paths.items():
            path.write_bytes(case.texts[key].encode("utf-8", "surrogateescape"))
        return paths

    def run(self, case: Case) -> Outcome:
        from click.testing import CliRunner

        from affpddl.cli import main
        from affpddl.diagnostics import DiagnosticError
        from affpddl.frontend import load

        folder = self.tmp / f"case{case.index}"
        paths = self.write(case, folder)
        # The files as the diagnostics see them: decoded, and named as given.
        files = {str(p): p.read_bytes().decode("utf-8", "replace") for p in paths.values()}
        args = [str(paths["domain"])] + ([str(paths["problem"])] if "problem" in paths else [])
        start = time.perf_counter()
        outcome = Outcome(case, "failed")
        try:
            try:
                load(*args)
                outcome.status = "loaded"
            except DiagnosticError as exc:
                errors = [d for d in exc.diagnostics if d.is_error]
                faults = position_faults(exc.diagnostics, files)
                if not errors:
                    outcome.detail = "DiagnosticError without an error: " + "; ".join(d.headline() for d in exc.diagnostics)
                elif faults:
                    outcome.detail = faults[0]
                else:
                    outcome.status = "rejected"
                    outcome.detail = errors[0].message
            except BaseException as exc:  # noqa: BLE001 - anything else is what the fuzzer looks for
                if isinstance(exc, KeyboardInterrupt):
                    raise
                frames = traceback.extract_tb(exc.__traceback__)
                at = next((f"{Path(f.filename).name}:{f.lineno}" for f in reversed(frames) if "affpddl" in f.filename), "?")
                outcome.detail = f"uncaught {type(exc).__name__} at {at}: {str(exc)[:200]}"
            if outcome.ok and self.cli_every and case.index % self.cli_every == 0:
                outcome.cli = True
                result = CliRunner().invoke(main, ["check", *args])
                faults = cli_faults(result, files, outcome.status == "loaded")
                if faults:
                    outcome.status = "failed"
                    outcome.detail = "affpddl check: " + faults[0]
        finally:
            outcome.seconds = time.perf_counter() - start
            if not outcome.ok and self.keep is not None:
                target = self.keep / f"case{case.index}"
                shutil.rmtree(target, ignore_errors=True)
                shutil.copytree(folder, target, symlinks=True)
                (target / "MUTATIONS").write_text(case.describe() + "\n" + outcome.detail + "\n", encoding="utf-8")
            shutil.rmtree(folder, ignore_errors=True)
        return outcome


def run_cases(pairs: list[Pair], seed: int, indices: Iterable[int], *, cli_every: int = 5,
              keep: Path | None = None) -> Iterator[Outcome]:
    with Runner(cli_every, keep) as runner:
        for index in indices:
            yield runner.run(make_case(pairs, seed, index))
