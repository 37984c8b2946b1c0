"""Parse domain and problem files into the AST, with syntax errors in PDDL terms.

The grammar is the data file `pddl.lark` beside this module.  lark's LALR
parser runs with the AST builder inline, so no parse tree is built.  When lark
stops, its parser stack still holds every form that was opened and not closed;
`_describe_syntax_error` reads that stack to say, for example,
"expected ')' to close '(:action pull' (opened at 12:3), found ':effect'".
"""

from __future__ import annotations

import re
import threading
from importlib import resources
from pathlib import Path

from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from affpddl.diagnostics import Diagnostic, DiagnosticError, Diagnostics, Severity, Source, Span, did_you_mean
from affpddl.grammar import ast
from affpddl.grammar.transformer import AstBuilder, Header

_lock = threading.Lock()
_parser: Lark | None = None
_builder = AstBuilder()

# Forms may nest this deep.  Published domains nest at most about ten levels; the
# compile pass and the planner walk formulas recursively, so a deeper file would
# exhaust Python's stack.  The lexer counts the parentheses as it reads them.
MAX_DEPTH = 100


class _TooDeep(Exception):
    def __init__(self, token: Token) -> None:
        self.token = token


class _Malformed(Exception):
    """A number run into more digits, points or letters (`0.0.33`, `0.05m`): the token and the whole word."""

    def __init__(self, token: Token, word: str) -> None:
        self.token = token
        self.word = word


_WORD_CHARS = frozenset("0123456789.+-_abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ")


class _Depth:
    """The nesting depth of the parentheses read so far in the file being parsed, and its text (to see what
    follows a number)."""

    __slots__ = ("depth", "text")

    def __init__(self) -> None:
        self.depth = 0
        self.text = ""

    def number(self, tok: Token) -> Token:
        """A number must end where a word ends: `0.0.33` is not the numbers 0.0 and .33."""
        end = tok.end_pos
        if end < len(self.text) and (self.text[end] in ".0123456789_" or self.text[end].isalpha()):
            while end < len(self.text) and self.text[end] in _WORD_CHARS:
                end += 1
            raise _Malformed(tok, self.text[tok.start_pos:end])
        return tok

    def open(self, tok: Token) -> Token:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise _TooDeep(tok)
        return tok

    def close(self, tok: Token) -> Token:
        self.depth -= 1
        return tok


_depth = _Depth()

# How each terminal is named in a message.
_TERMINAL_WORDS = {
    "LPAR": "'('",
    "RPAR": "')'",
    "DASH": "'-'",
    "EQUALS": "'='",
    "NAME": "a name",
    "VARIABLE": "a ?variable",
    "KEYWORD": "a :keyword",
    "NUMBER": "a number",
    "STRING": "a \"string\"",
    "METRIC_OP": "an operator (+ - * /)",
    "$END": "the end of the file",
}

# What may follow '(' at the top of a domain or problem, and inside an action.
DOMAIN_SECTIONS = (
    ":requirements", ":types", ":constants", ":predicates", ":functions",
    ":properties", ":relations", ":attachments", ":action",
)
PROBLEM_SECTIONS = (":domain", ":requirements", ":objects", ":init", ":goal", ":metric", ":scene")
ACTION_PARTS = (":parameters", ":precondition", ":effect", ":semantics")

# Parts of PDDL beyond what affpddl plans with: named, so that a user is told
# the feature is out of scope rather than that the file is malformed.
UNSUPPORTED = {
    ":durative-action": "durative actions (PDDL 2.1) are not supported",
    ":derived": "derived predicates (PDDL 2.2) are not supported",
    ":constraints": "state-trajectory constraints (PDDL 3) are not supported",
    ":process": "processes (PDDL+) are not supported",
    ":event": "events (PDDL+) are not supported",
    "decrease": "numeric effects other than 'increase' of an action cost are not supported",
    "assign": "numeric effects other than 'increase' of an action cost are not supported",
    "scale-up": "numeric effects other than 'increase' of an action cost are not supported",
    "scale-down": "numeric effects other than 'increase' of an action cost are not supported",
    "preference": "preferences (PDDL 3) are not supported",
}


def _get_parser() -> Lark:
    global _parser
    if _parser is None:
        grammar = resources.files("affpddl.grammar").joinpath("pddl.lark").read_text(encoding="utf-8")
        from affpddl.grammar.tables import load_parser

        _parser = load_parser(grammar, Lark, parser="lalr", lexer="contextual", transformer=_builder, start="start",
                              lexer_callbacks={"LPAR": _depth.open, "RPAR": _depth.close,
                                               "NUMBER": _depth.number})
    return _parser


def parse_source(source: Source, diagnostics: Diagnostics) -> ast.Domain | ast.Problem:
    """Parse one file.  Warnings and recoverable errors go to `diagnostics`;
    a syntax error raises `DiagnosticError` with everything found so far."""
    with _lock:
        parser = _get_parser()
        _builder.reset(source, diagnostics)
        _depth.depth = 0
        _depth.text = source.text
        try:
            return parser.parse(source.text)
        except UnexpectedInput as exc:
            diagnostics.extend([_describe_syntax_error(source, exc)])
            raise DiagnosticError(diagnostics.sorted()) from None
        except _Malformed as exc:
            tok = exc.token
            span = Span(source, tok.line, tok.column, tok.line, tok.column + len(exc.word))
            diagnostics.error(span, f"malformed number '{exc.word}'")
            raise DiagnosticError(diagnostics.sorted()) from None
        except _TooDeep as exc:
            message = f"forms nested more than {MAX_DEPTH} deep: affpddl reads at most {MAX_DEPTH} levels of parentheses"
            diagnostics.error(_token_span(source, exc.token), message)
            raise DiagnosticError(diagnostics.sorted()) from None


def parse_file(path: str | Path, diagnostics: Diagnostics) -> ast.Domain | ast.Problem:
    return parse_source(Source.read(path), diagnostics)


# ------------------------------------------------------------------ errors --


def _end_span(source: Source) -> Span:
    """The position just after the last character that is not blank or a comment."""
    lines = source.text.split("\n")  # as the lexer counts lines: a form feed or U+2028 does not end one
    for index in range(len(lines) - 1, -1, -1):
        code = lines[index].split(";", 1)[0].rstrip()
        if code:
            return Span(source, index + 1, len(code) + 1, index + 1, len(code) + 2)
    return Span(source, 1, 1, 1, 2)


def _token_span(source: Source, tok: Token) -> Span:
    return Span(source, tok.line, tok.column, tok.end_line or tok.line, tok.end_column or tok.column + 1)


def _read_stack(exc: UnexpectedToken) -> tuple[list[tuple[Token, str, Token | None]], tuple[Token, str, Token] | None]:
    """The forms still open when the parser stopped, outermost first, each as
    its '(' token, a short description such as '(:action pull' and the token
    of its head word (None when it has none); and the outermost form if the
    parser had already closed it, with the ')' that closed it."""
    try:
        stack = exc.interactive_parser.parser_state.value_stack
    except AttributeError:
        return [], None
    forms: list[tuple[Token, str, Token | None]] = []
    closed: tuple[Token, str, Token] | None = None
    for index, item in enumerate(stack):
        if isinstance(item, Token) and item.type == "RPAR":
            # A ')' not yet reduced (the parser stopped on the token after it) closes a form.
            if forms:
                opener, form, _ = forms.pop()
                if not forms:
                    closed = (opener, form, item)
        elif isinstance(item, Token) and item.type == "LPAR":
            words = []
            head = None
            for follower in stack[index + 1 : index + 3]:
                if isinstance(follower, Token) and follower.type not in ("LPAR", "RPAR"):
                    words.append(str(follower))
                    head = head or follower
                elif isinstance(follower, Header):
                    words.append(f"({follower.kind} {follower.name.text})")
                else:
                    break
            forms.append((item, "(" + " ".join(words), head))
    return forms, (closed if not forms else None)


def _found(tok: Token) -> str:
    return "the end of the file" if tok.type == "$END" else f"'{tok}'"


def _terminal_word(name: str) -> str:
    """How a terminal is named in a message: a class of token, or a keyword's text."""
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    for term in _get_parser().terminals:
        if term.name == name and term.pattern.type == "str":
            return f"'{term.pattern.value}'"
    return ""


def _part_choices(forms: list[tuple[Token, str, Token | None]], tok: Token) -> tuple[str, tuple[str, ...]] | None:
    """If `tok` stands where a section or an action part is expected, the kind and the known names."""
    head = forms[-1][1].lower()
    if head.startswith("(:action") and tok.type == "KEYWORD":
        return "action part", ACTION_PARTS
    if head == "(" and len(forms) == 2:
        outer = forms[0][1].lower()
        if outer.startswith("(define (domain"):
            return "domain section", DOMAIN_SECTIONS
        if outer.startswith("(define (problem"):
            return "problem section", PROBLEM_SECTIONS
    return None


def _describe_syntax_error(source: Source, exc: UnexpectedInput) -> Diagnostic:
    if isinstance(exc, UnexpectedCharacters):
        char = source.text[exc.pos_in_stream] if exc.pos_in_stream < len(source.text) else ""
        span = Span(source, exc.line, exc.column, exc.line, exc.column + 1)
        before = source.text[: exc.pos_in_stream].rstrip()
        if char == '"':
            message = "unterminated string: a string must end with '\"' on the same line"
        elif char in "<>" and before.endswith("("):
            message = "numeric conditions are not supported (affpddl reads action costs only)"
        else:
            message = f"unexpected character '{char}'"
        return Diagnostic(Severity.ERROR, span, message)

    assert isinstance(exc, UnexpectedToken)
    tok = exc.token
    span = _end_span(source) if tok.type == "$END" else _token_span(source, tok)
    try:
        accepts = set(exc.interactive_parser.accepts())
    except Exception:  # pragma: no cover - depends on lark offering an interactive parser
        accepts = set(exc.expected)
    forms, closed = _read_stack(exc)
    text = str(tok)

    def error(message: str) -> Diagnostic:
        return Diagnostic(Severity.ERROR, span, message)

    if not forms:
        if tok.type == "$END":
            what = "holds only comments" if source.text.strip() else "is empty"
            return error(f"the file {what}: expected '(define (domain NAME) ...' or '(define (problem NAME) ...'")
        if closed is not None:
            # The whole file's form is complete and more follows: a ')' too many.
            opener, form, closer = closed
            opened = f"{opener.line}:{opener.column}"
            if tok.type == "RPAR":
                return error(f"unmatched ')': '{form}' (opened at {opened}) was already closed at {closer.line}:{closer.column}")
            if tok.type == "LPAR" and re.match(r"\(\s*define\b", source.text[tok.start_pos :], re.IGNORECASE):
                return error(f"a second '(define' after '{form}' (opened at {opened}); a file holds one domain or one problem")
            return Diagnostic(
                Severity.ERROR,
                _token_span(source, closer),
                f"this ')' closes '{form}' (opened at {opened}), but the file goes on at {tok.line}:{tok.column}; "
                f"is there one ')' too many?",
            )
        return error(f"expected '(define', found {_found(tok)}")
    if text.lower() in UNSUPPORTED:
        return error(UNSUPPORTED[text.lower()])
    head = forms[-1][2]
    if (
        head is not None and str(head).lower() == "at" and tok.type == "NUMBER"
        and len(forms) >= 2 and forms[-2][1].lower().startswith("(:init")
    ):
        return Diagnostic(Severity.ERROR, _token_span(source, head), "timed initial literals (PDDL 2.2) are not supported")
    if head is not None and head.type == "NAME" and str(head).lower() in UNSUPPORTED and tok.type in ("LPAR", "NUMBER"):
        # (decrease (total-cost) 1) reads as an atom until its first argument.
        return Diagnostic(Severity.ERROR, _token_span(source, head), UNSUPPORTED[str(head).lower()])

    choices = _part_choices(forms, tok)
    if choices is not None and text.lower() not in choices[1]:
        kind, names = choices
        hint = did_you_mean(text, names)
        return error(f"unknown {kind} '{text}'{hint}" if hint else f"unknown {kind} '{text}'; expected one of {', '.join(names)}")

    opener, form, _ = forms[-1]
    where = f"{opener.line}:{opener.column}"
    if "RPAR" in accepts and tok.type != "RPAR":
        return error(f"expected ')' to close '{form}' (opened at {where}), found {_found(tok)}")

    words = [w for w in (_terminal_word(a) for a in sorted(accepts, key=lambda n: (n != "LPAR", n))) if w]
    if len(words) > 6:
        wanted = ", ".join(words[:6]) + ", ..."
    elif len(words) > 1:
        wanted = "one of " + ", ".join(words)
    else:
        wanted = words[0] if words else "something else"
    if tok.type == "RPAR":
        return error(f"'{form}' (opened at {where}) ends too early: expected {wanted}, found ')'")
    return error(f"expected {wanted} in '{form}', found {_found(tok)}")
