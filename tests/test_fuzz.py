"""The front end under the grammar-aware mutation fuzzer (tests/fuzzing.py), and the faults it found.

A fixed-seed sample of 500 cases: 200 over the project's own domains and problems (always run) and
300 over the IPC corpus (skipped only when the corpus is absent).  Every case must load, or be
rejected with every diagnostic at a FILE:LINE:COL inside the files and `affpddl check` (every fifth
case) exiting 2 with positioned headlines.  `python bench/fuzz.py --cases 10000` runs more.

The regressions below are the faults the fuzzer found, each with the smallest input that shows it
(a too-deep nesting is also in tests/errors/nesting-too-deep.pddl).
"""

from __future__ import annotations

import collections
import random

import pytest
from click.testing import CliRunner

import fuzzing
from affpddl.cli import main
from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity, Source, Span
from affpddl.frontend import load
from affpddl.grammar.parser import MAX_DEPTH

SEED = 20240611
CHUNK = 50
PARTS = [("project", i) for i in range(4)] + [("corpus", i) for i in range(6)]  # 200 + 300 cases


@pytest.mark.parametrize("part, chunk", PARTS, ids=[f"{p}-{i}" for p, i in PARTS])
def test_fuzz_sample(part, chunk):
    if part == "project":
        pairs = fuzzing.project_pairs()
        assert len(pairs) >= 4, "the project's domains and problems were not found"
    else:
        pairs = fuzzing.ipc_pairs()
        if not pairs:
            pytest.skip(f"IPC corpus not found at {fuzzing.ipc_dir()} (set AFFPDDL_IPC)")
    outcomes = list(fuzzing.run_cases(pairs, SEED + (part == "corpus"), range(chunk * CHUNK, (chunk + 1) * CHUNK)))
    failures = [o.report() for o in outcomes if not o.ok]
    assert not failures, f"{len(failures)} of {len(outcomes)} cases failed:\n" + "\n".join(failures)
    status = collections.Counter(o.status for o in outcomes)
    assert status["rejected"] >= CHUNK // 2, status  # the mutations do break the files
    assert sum(o.cli for o in outcomes) == CHUNK // 5


def test_a_case_is_the_same_every_time_and_says_how_it_was_made():
    pairs = fuzzing.project_pairs()
    a, b = fuzzing.make_case(pairs, 7, 123), fuzzing.make_case(pairs, 7, 123)
    assert a.texts == b.texts and a.mutations == b.mutations
    assert a.mutations and a.describe().startswith("case 123: ")
    assert any(a.texts[k] != fuzzing._read(getattr(a.pair, k)) for k in a.texts)


def test_every_mutation_changes_a_file():
    text = fuzzing._read(fuzzing.ROOT / "problems" / "push-screwdriver.pddl")
    toks = fuzzing.tokens(text)
    for mutation in fuzzing.MUTATIONS:
        for seed in range(20):
            done = mutation.run(random.Random(seed), text, toks)
            if done:
                edits, what = done
                assert fuzzing._apply(text, edits) != text, (mutation.name, what)
                break
        else:
            pytest.fail(f"mutation {mutation.name} never applies")


def test_the_oracle_catches_what_it_must(monkeypatch):
    """A crash, a diagnostic without a position, and one outside the file are failures."""
    source = Source("f.pddl", "(define\n  (domain d))\n")
    files = {"f.pddl": source.text}
    assert fuzzing.position_faults([Diagnostic(Severity.ERROR, Span(source, 2, 3, 2, 4), "ok")], files) == []
    assert fuzzing.position_faults([Diagnostic(Severity.ERROR, Span(source, 2, 14, 2, 15), "ok")], files) == []
    bad = [Diagnostic.at_file("f.pddl", "no position"), Diagnostic(Severity.ERROR, Span(source, 4, 1, 4, 2), "beyond"),
           Diagnostic(Severity.ERROR, Span(source, 1, 9, 1, 10), "past the end of the line")]
    assert [f.split(":")[0] for f in fuzzing.position_faults(bad, files)] == [
        "no position", "line 4 is outside the file (3 lines)", "column 9 is outside line 1 (7 characters)"]

    case = fuzzing.make_case(fuzzing.project_pairs(), 0, 5)

    def boom(*args):
        raise RecursionError("maximum recursion depth exceeded")

    monkeypatch.setattr("affpddl.frontend.load", boom)
    with fuzzing.Runner() as runner:
        outcome = runner.run(case)
    assert not outcome.ok and outcome.detail.startswith("uncaught RecursionError")


# ------------------------------------------------------------------------------ regressions --

def check(tmp_path, text: str | bytes, name: str = "d.pddl"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path, CliRunner().invoke(main, ["check", str(path)])


def test_forms_nested_deeper_than_the_limit_are_an_error_not_a_crash(tmp_path):
    # Found as a RecursionError in the compile pass (exit 70) for a precondition nested 4000 deep.
    for depth in (MAX_DEPTH + 1, 4000):
        text = f"(define (domain d) (:predicates (p)) (:action a :parameters () :precondition {'(not ' * depth}(p){')' * depth} :effect (p)))"
        path, result = check(tmp_path, text)
        assert result.exit_code == 2, result.output
        column = text.index("(not ") + 1 + 5 * (MAX_DEPTH - 2)  # (define and (:action are two levels
        assert result.stderr.splitlines()[0] == (
            f"{path}:1:{column}: error: forms nested more than {MAX_DEPTH} deep: affpddl reads at most "
            f"{MAX_DEPTH} levels of parentheses")


def test_forms_nested_as_deep_as_the_limit_are_read_and_planned(tmp_path):
    nots = 2 * ((MAX_DEPTH - 3) // 2)  # (define, (:action and the atom take three levels; an even number of nots
    domain = tmp_path / "d.pddl"
    domain.write_text(f"(define (domain d) (:requirements :negative-preconditions) (:predicates (p) (q)) "
                      f"(:action a :parameters () :precondition {'(not ' * nots}(p){')' * nots} :effect (q)))")
    problem = tmp_path / "p.pddl"
    problem.write_text("(define (problem p) (:domain d) (:init (p)) (:goal (q)))")
    result = CliRunner().invoke(main, ["plan", str(domain), str(problem), "--format", "plan"])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[0] == "(a)"


@pytest.mark.parametrize("separator", ["\x0c", "\x0b", "\x1c", "\x85", "\u2028", "\r"])
def test_a_character_that_python_takes_for_a_line_break_does_not_shift_the_lines(tmp_path, separator):
    # Found: the source line under a headline was another line of the file (str.splitlines breaks
    # lines at form feeds, U+2028 and the like, the parser only at '\n'), and the position at the
    # end of a truncated file could be on a line past its end.
    text = f"; a comment{separator}with a break\n(define (domain d)\n  (:predicates (p))\n  (:action a :effect (q)))\n"
    path, result = check(tmp_path, text)
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"{path}:4:23: error: undeclared predicate 'q'",
        "      (:action a :effect (q)))",
        "                          ^",
    ]
    path, result = check(tmp_path, text.replace("(:action a :effect (q)))\n", f"(:action a ; open{separator}\n"))
    assert result.exit_code == 2
    assert result.stderr.splitlines()[0] == (
        f"{path}:4:13: error: expected ')' to close '(:action a' (opened at 4:3), found the end of the file")


def test_control_characters_are_not_printed_raw(tmp_path):
    # Found: a NUL or a stray '\x85' went into the headline and the source line as they were, which
    # broke the output into more lines (and could carry terminal escape sequences).
    path, result = check(tmp_path, "(define (domain d)\n  (:predicates (p\x00)))\n")
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"{path}:2:18: error: unexpected character '\\x00'",
        "      (:predicates (p )))",
        "                     ^",
    ]
    path, result = check(tmp_path, '(define (domain d) (:requirements :semantics) (:predicates (p))\n'
                                   '  (:attachments (p "\x1b[31mred")))\n')
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"{path}:2:20: error: a quoted evaluator must be 'python:module:function', not '\\x1b[31mred'",
        '      (:attachments (p " [31mred")))',
        "                       ^~~~~~~~~~",
    ]


def test_an_invalid_utf8_byte_shows_its_whole_line_and_its_column_in_characters(tmp_path):
    # Found: the line was shown only up to the bad byte; the column counted the bytes of earlier
    # non-ASCII characters in the file.
    path, result = check(tmp_path, "; caf\u00e9 cr\u00e8me\n(define (domain d)\n  (:predicates (cl\xffear)))\n".encode("utf-8")
                         .replace(b"\xc3\xbf", b"\xff"))
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"{path}:3:19: error: invalid UTF-8 byte 0xff",
        "      (:predicates (cl\ufffdear)))",
        "                      ^",
    ]
    with pytest.raises(DiagnosticError) as caught:
        load(path)
    assert caught.value.diagnostics[0].span.source.line_text(3) == "  (:predicates (cl\ufffdear)))"
