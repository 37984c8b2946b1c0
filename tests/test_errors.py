"""The corpus of bad inputs in tests/errors/: each case's first diagnostic, exactly.

A case is `tests/errors/NAME.pddl` holding one fault, and `NAME.expected` the
first line `affpddl check` prints on stderr for it.  A domain case is checked
alone; a problem case names its domain in its first line, `; domain: FILE`
(relative to tests/errors/, the good shared domains are in tests/errors/domains/).
The command runs in tests/errors/ with relative paths, so a line reads
`NAME.pddl:LINE:COL: error: message`, followed by the source line and a caret.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl.cli import main

ERRORS = Path(__file__).parent / "errors"
CASES = sorted(path.name for path in ERRORS.glob("*.pddl"))  # domains/ and multi/ are not cases
DOMAIN_LINE = re.compile(r";\s*domain:\s*(\S+)")
HEADLINE = re.compile(r"(?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<severity>error|warning): ")
CARET = re.compile(r"    (?P<indent> *)\^~*")


def check(*paths: str, monkeypatch: pytest.MonkeyPatch):
    """`affpddl check PATHS...` run in tests/errors/, in-process."""
    monkeypatch.chdir(ERRORS)
    return CliRunner().invoke(main, ["check", *paths])


def case_args(name: str) -> list[str]:
    """The files to check for a case: its domain first, if it is a problem."""
    lines = (ERRORS / name).read_text(encoding="utf-8").splitlines()
    match = DOMAIN_LINE.match(lines[0]) if lines else None
    return [match.group(1), name] if match else [name]


def test_the_corpus_is_large_and_complete():
    assert len(CASES) >= 30
    expected = sorted(path.name for path in ERRORS.glob("*.expected"))
    assert expected == sorted(name.removesuffix(".pddl") + ".expected" for name in CASES)
    for name in CASES:
        for path in case_args(name)[:-1]:
            assert (ERRORS / path).is_file(), f"{name} names a missing domain {path}"


@pytest.mark.parametrize("domain", sorted(p.name for p in (ERRORS / "domains").glob("*.pddl")))
def test_shared_domains_are_clean(domain, monkeypatch):
    """A problem case's fault must be its own: the shared domains pass without a warning."""
    result = check(f"domains/{domain}", monkeypatch=monkeypatch)
    assert result.exit_code == 0, result.output
    assert result.stderr == ""


@pytest.mark.parametrize("name", CASES)
def test_first_diagnostic(name, monkeypatch):
    expected = (ERRORS / name).with_suffix(".expected").read_text(encoding="utf-8").splitlines()
    assert len(expected) == 1, f"{name}: the .expected file holds exactly one line"
    result = check(*case_args(name), monkeypatch=monkeypatch)

    assert "Traceback" not in result.output
    assert "internal error" not in result.stderr
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert lines, "nothing on stderr"
    assert lines[0] == expected[0]

    # The fault is the case's only one (no follow-on error, no warning) and in the case's own file.
    headlines = [line for line in lines if HEADLINE.match(line)]
    assert headlines == [lines[0]], "a case should hold exactly one fault"
    head = HEADLINE.match(lines[0])
    assert head and head["file"] == name and head["severity"] == "error"

    # The source line and a caret under the column, unless the line is blank (an empty file).
    line, col = int(head["line"]), int(head["col"])
    source = (ERRORS / name).read_text(encoding="utf-8").splitlines()
    text = source[line - 1].expandtabs(1) if line <= len(source) else ""
    if not text.strip():
        assert len(lines) == 1
        return
    assert len(lines) >= 3
    assert lines[1] == "    " + text
    caret = CARET.fullmatch(lines[2])
    assert caret, f"no caret line: {lines[2]!r}"
    assert len(caret["indent"]) == col - 1


def test_several_independent_semantic_errors_are_reported_in_one_run(monkeypatch):
    result = check("multi/several-semantic-faults.pddl", monkeypatch=monkeypatch)
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if ": error: " in line]
    prefix = "multi/several-semantic-faults.pddl"
    assert errors == [
        f"{prefix}:4:52: error: property 'support' needs :static or :dynamic (or a :subtype-of one that has it)",
        f"{prefix}:7:35: error: undeclared property 'poze'; did you mean 'pose'?",
        f"{prefix}:8:40: error: undeclared relation 'reachabel'; did you mean 'reachable'?",
        f"{prefix}:9:23: error: unknown evaluator 'can-reach-objct'; did you mean 'can-reach-object'?",
        f"{prefix}:13:21: error: action 'squash' changes the static property 'rigidity' of ?o; "
        "only :dynamic properties can be changed",
        f"{prefix}:13:64: error: unbound variable ?q in the :semantics of action 'squash'",
    ]
    assert result.stderr.splitlines()[-1] == "6 errors"
