"""docs/language.md stays true: its examples check, its transcripts are real, its tables match the code.

The conventions are stated at the top of the document:

- every ```pddl block is a complete file that checks with no error and no warning; a domain block
  is checked alone, a problem block against the nearest domain block above it;
- ```lisp blocks are fragments, or files shown for their messages, and are not checked alone;
- a ```text block that starts with `$ affpddl ...` is a transcript: the command is run on the
  files it names (the nearest block above of that domain or problem name, plus ".pddl") and its
  output and exit code must be the ones shown;
- the tables of requirements, unsupported features, built-in relations, evaluators, scene
  attributes, shapes and exit codes list exactly what the code has.
"""

from __future__ import annotations

import re
import shlex
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main
from affpddl.diagnostics import DiagnosticError
from affpddl.frontend import load
from affpddl.grammar.parser import UNSUPPORTED
from affpddl.model import requirements as req
from affpddl.model.relations import BUILTIN_RELATIONS, builtin_relation
from affpddl.model.scene import ENTRY_KEYS, SHAPES
from affpddl.model.registry import EVALUATORS, ROBOT_MODELS

DOC = Path(__file__).resolve().parents[1] / "docs" / "language.md"
TEXT = DOC.read_text(encoding="utf-8")

# A fenced block, possibly indented (inside a list item); the closing fence has the same indent.
_FENCE = re.compile(r"^(?P<indent>[ ]*)```(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)```[ ]*$", re.M | re.S)
_HEAD = re.compile(r"\(\s*define\s*\(\s*(domain|problem)\s+([^\s()]+)\s*\)", re.I)
KNOWN_FENCES = {"pddl", "lisp", "text", "sh"}


@dataclass(frozen=True)
class Block:
    info: str
    body: str
    line: int  # of the opening fence, from 1

    @property
    def head(self) -> tuple[str, str] | None:
        """('domain' | 'problem', NAME) if the block is a whole file, else None."""
        code = "\n".join(line.split(";", 1)[0] for line in self.body.splitlines())
        m = _HEAD.match(code.strip())
        return (m.group(1).lower(), m.group(2)) if m else None


def _blocks() -> list[Block]:
    out = []
    for m in _FENCE.finditer(TEXT):
        body = textwrap.dedent(m.group("body"))
        out.append(Block(m.group("info").strip(), body, TEXT.count("\n", 0, m.start()) + 1))
    return out


BLOCKS = _blocks()


def _pddl_cases() -> list[tuple[Block, Block | None]]:
    """Each ```pddl block, with the domain block it is checked against if it is a problem."""
    cases = []
    domain: Block | None = None
    for block in BLOCKS:
        if block.info != "pddl":
            continue
        head = block.head
        if head is not None and head[0] == "domain":
            domain = block
            cases.append((block, None))
        else:
            cases.append((block, domain))
    return cases


PDDL_CASES = _pddl_cases()


def test_the_document_has_examples():
    assert len(PDDL_CASES) >= 5
    assert len(TRANSCRIPTS) >= 5
    assert sum(1 for b in BLOCKS if b.info == "lisp") >= 10


@pytest.mark.parametrize("block", BLOCKS, ids=[f"line{b.line}" for b in BLOCKS])
def test_fence_is_known(block: Block):
    where = f"docs/language.md:{block.line}"
    assert block.info in KNOWN_FENCES, f"{where}: fence '{block.info}' (use pddl, lisp, text or sh)"


@pytest.mark.parametrize(
    "block,domain", PDDL_CASES, ids=[f"line{b.line}-{(b.head or ('?', '?'))[1]}" for b, _ in PDDL_CASES]
)
def test_pddl_block_checks_clean(block: Block, domain: Block | None, tmp_path: Path):
    where = f"docs/language.md:{block.line}"
    head = block.head
    assert head is not None, (
        f"{where}: a ```pddl block must be a whole domain or problem file (use ```lisp for a fragment)"
    )
    kind, name = head
    if kind == "domain":
        domain_path = tmp_path / f"{name}.pddl"
        domain_path.write_text(block.body, encoding="utf-8")
        problem_path = None
    else:
        assert domain is not None, f"{where}: a problem block needs a ```pddl domain block above it"
        domain_path = tmp_path / "domain.pddl"
        domain_path.write_text(domain.body, encoding="utf-8")
        problem_path = tmp_path / f"{name}.pddl"
        problem_path.write_text(block.body, encoding="utf-8")
    try:
        task = load(domain_path, problem_path)
    except DiagnosticError as exc:
        pytest.fail(f"{where} does not check:\n" + "\n".join(d.render() for d in exc.diagnostics))
    assert not task.diagnostics, f"{where} checks with warnings:\n" + "\n".join(d.render() for d in task.diagnostics)


# ------------------------------------------------------------ transcripts --


def _transcripts() -> list[tuple[int, Block]]:
    return [(i, b) for i, b in enumerate(BLOCKS) if b.info == "text" and b.body.startswith("$ affpddl ")]


TRANSCRIPTS = _transcripts()


def _file_for(name: str, before: int) -> Block | None:
    """The nearest block above BLOCKS[before] that is a file named NAME.pddl."""
    stem = name[: -len(".pddl")].lower() if name.endswith(".pddl") else None
    for block in reversed(BLOCKS[:before]):
        head = block.head
        if stem is not None and head is not None and head[1].lower() == stem:
            return block
    return None


def _steps(body: str) -> list[tuple[str, list[str]]]:
    """The commands of a transcript, each with the lines it printed."""
    steps: list[tuple[str, list[str]]] = []
    for line in body.rstrip("\n").splitlines():
        if line.startswith("$ "):
            steps.append((line[2:], []))
        else:
            steps[-1][1].append(line)
    return steps


def _lines(text: str) -> list[str]:
    return [line.rstrip() for line in text.rstrip("\n").splitlines()]


@pytest.mark.parametrize("index,block", TRANSCRIPTS, ids=[f"line{b.line}" for _, b in TRANSCRIPTS])
def test_transcript_is_real(index: int, block: Block, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(tmp_path)
    where = f"docs/language.md:{block.line}"
    last_code = None
    for command, expected in _steps(block.body):
        if command == "echo $?":
            assert last_code is not None, f"{where}: 'echo $?' before any command"
            assert expected == [str(last_code)], f"{where}: the exit code is {last_code}, not {expected}"
            continue
        argv = shlex.split(command)
        assert argv[0] == "affpddl", f"{where}: a transcript runs affpddl, not '{command}'"
        for arg in argv[1:]:
            source = _file_for(arg, index)
            if source is not None:
                (tmp_path / arg).write_text(source.body, encoding="utf-8")
        result = CliRunner().invoke(main, argv[1:])
        assert result.exit_code != exitcodes.INTERNAL, result.output
        last_code = result.exit_code
        assert _lines(result.output) == [line.rstrip() for line in expected], (
            f"{where}: '{command}' prints\n{result.output}"
        )


# ----------------------------------------------------------------- tables --


def _table_after(marker: str) -> list[list[str]]:
    """The rows (cells, backticks kept) of the first table after the line that contains `marker`."""
    lines = TEXT.splitlines()
    start = next((i for i, line in enumerate(lines) if marker in line), None)
    assert start is not None, f"docs/language.md has no '{marker}'"
    rows: list[list[str]] = []
    for line in lines[start + 1:]:
        if line.startswith("|"):
            rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
        elif rows:
            break
    assert len(rows) > 2, f"no table after '{marker}'"
    return rows[2:]  # without the header and the |---| line


def _code(cell: str) -> list[str]:
    """The `code` spans of a cell."""
    return re.findall(r"`([^`]*)`", cell)


def test_evaluator_table_lists_exactly_the_registry():
    rows = _table_after("#### Built-in evaluators")
    names = [_code(r[0])[0] for r in rows]
    assert len(names) == len(set(names)), "an evaluator is listed twice"
    assert set(names) == set(EVALUATORS), (
        f"missing from the doc: {sorted(set(EVALUATORS) - set(names))}; "
        f"not in the registry: {sorted(set(names) - set(EVALUATORS))}"
    )
    for row in rows:
        spec = EVALUATORS[_code(row[0])[0]]
        assert row[1] == spec.kind, f"{spec.name} evaluates a {spec.kind}"
        assert tuple(s.strip() for s in row[2].split(",")) == spec.slots, f"{spec.name} takes {spec.slots}"
        assert row[3], f"{spec.name}: say what it computes"


def test_builtin_relation_table():
    rows = _table_after("### 2.4 Built-in relations")
    documented = {}
    for row in rows:
        name = _code(row[0])[0]
        documented[name] = None if row[1] == "any number" else int(row[1])
    assert documented == {r.name: r.params for r in BUILTIN_RELATIONS.values()}
    assert builtin_relation("exists") is BUILTIN_RELATIONS["existence"]
    assert "`exists` is a synonym of `existence`" in TEXT


def test_requirement_tables():
    supported = {_code(r[0])[0] for r in _table_after("### 1.1 Requirements")}
    assert supported == set(req.SUPPORTED)
    unsupported = {_code(r[0])[0] for r in _table_after("### 1.4 What is not supported")}
    assert unsupported == set(req.KNOWN_UNSUPPORTED)


def test_unsupported_feature_messages(tmp_path: Path):
    documented = set()
    for row in _table_after("The message names the feature:"):
        documented.update(_code(row[1]))
    # Every message the parser has for an unsupported feature is in the table, and each one in the
    # table is a message affpddl gives.
    assert set(UNSUPPORTED.values()) <= documented
    numeric = tmp_path / "numeric.pddl"
    numeric.write_text("(define (domain n) (:predicates (p)) (:action a :precondition (> 1 0) :effect (p)))")
    ftype = tmp_path / "ftype.pddl"
    ftype.write_text("(define (domain f) (:requirements :action-costs) (:functions (f) - object))")
    extra = set()
    for path in (numeric, ftype):
        with pytest.raises(DiagnosticError) as exc:
            load(path)
        extra.update(d.message for d in exc.value.diagnostics)
    assert documented <= set(UNSUPPORTED.values()) | extra


@pytest.mark.parametrize(
    "marker,kinds",
    [
        ("### 3.2 `robot`", ("robot",)),
        ("### 3.3 `body`", ("body",)),
        ("### 3.4 `obstacle` and `region`", ("obstacle", "region")),
    ],
)
def test_scene_attribute_tables(marker: str, kinds: tuple[str, ...]):
    attributes = [_code(r[0])[0] for r in _table_after(marker)]
    for kind in kinds:
        assert len(attributes) == len(set(attributes)), f"an attribute is listed twice after '{marker}'"
        assert set(attributes) == set(ENTRY_KEYS[kind]), f"the {kind} attributes are {ENTRY_KEYS[kind]}"


def test_robot_models():
    model_row = next(r for r in _table_after("### 3.2 `robot`") if _code(r[0]) == [":model"])
    assert set(_code(model_row[1])) == set(ROBOT_MODELS)


def test_scene_kinds_and_shapes():
    assert "There are four kinds." in TEXT and len(ENTRY_KEYS) == 4
    shapes = [_code(r[0])[0] for r in _table_after("### 3.5 Shapes")]
    assert tuple(shapes) == tuple(SHAPES)


def test_exit_code_table():
    rows = _table_after("### Exit codes")
    documented = {int(r[0]) for r in rows}
    codes = {exitcodes.OK, exitcodes.NO_PLAN, exitcodes.BAD_INPUT, exitcodes.LIMIT, exitcodes.INTERNAL}
    assert documented == codes
