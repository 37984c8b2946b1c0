"""Plain PDDL export: it reads back as the same plain model, and independent
readers (Fast Downward's translator, the `pddl` package) accept it.

The IPC corpus is read in place (see conftest.py); the exported files go to tmp.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main
from affpddl.export import domain_text, plain_domain, plain_problem, problem_features, problem_text
from affpddl.frontend import load
from affpddl.model import model as m
from affpddl.model import requirements as req

ROOT = Path(__file__).resolve().parents[1]
TOOLUSE_DOMAIN = ROOT / "domains" / "tooluse.pddl"
TOOLUSE_PROBLEM = ROOT / "problems" / "push-screwdriver.pddl"
READER_PROBLEMS = 2  # problems per corpus domain given to the other readers: enough to cover the domain
FD_TIMEOUT = 120  # seconds per translator run; the small problems take well under one


@dataclasses.dataclass
class Exported:
    domain: m.Domain  # the plain model
    domain_file: Path
    problems: list[tuple[Path, m.Problem, Path]]  # (source, plain model, exported file)


def export(domain: Path, problems, out: Path) -> Exported:
    """Load DOMAIN (and each problem against it), write the plain PDDL to OUT."""
    out.mkdir(parents=True, exist_ok=True)
    plain = plain_domain(load(domain).domain)
    domain_file = out / "domain.pddl"
    domain_file.write_text(domain_text(plain), encoding="utf-8")
    written = []
    for problem in problems:
        task = load(domain, problem)
        plain_p = plain_problem(task.problem, task.domain)
        target = out / f"problem-{problem.name}"
        target.write_text(problem_text(plain_p), encoding="utf-8")
        written.append((problem, plain_p, target))
    return Exported(plain, domain_file, written)


# -------------------------------------------------------------- round trip --


def assert_round_trip(ex: Exported) -> None:
    again = load(ex.domain_file).domain
    assert again == ex.domain
    # Printing the re-read model again gives the same text: export is a fixpoint.
    assert domain_text(plain_domain(again)) == ex.domain_file.read_text(encoding="utf-8")
    for source, plain_p, target in ex.problems:
        task = load(ex.domain_file, target)
        assert task.domain == ex.domain
        assert task.problem == plain_p, f"{source.name}: the re-read problem differs"
        assert problem_text(plain_problem(task.problem, task.domain)) == target.read_text(encoding="utf-8")


def test_round_trip(ipc_domain, tmp_path):
    assert_round_trip(export(ipc_domain.domain, ipc_domain.problems, tmp_path))


def test_round_trip_of_the_semantic_example(tmp_path):
    task = load(TOOLUSE_DOMAIN, TOOLUSE_PROBLEM)
    assert task.domain.has_semantics and task.problem.scene is not None
    ex = export(TOOLUSE_DOMAIN, [TOOLUSE_PROBLEM], tmp_path)
    assert_round_trip(ex)
    assert not ex.domain.has_semantics and ex.problems[0][1].scene is None
    text = ex.domain_file.read_text(encoding="utf-8") + ex.problems[0][2].read_text(encoding="utf-8")
    for word in (":semantics", ":properties", ":relations", ":attachments", ":scene"):
        assert word not in text


# ---------------------------------------------------- Fast Downward reads it --


def fd_translate(domain: Path, problem: Path, tmp_path: Path) -> None:
    sas = tmp_path / f"{problem.stem}.sas"
    run = subprocess.run(
        [sys.executable, "-m", "fast_downward.translate", str(domain), str(problem), "--sas-file", str(sas)],
        capture_output=True, text=True, timeout=FD_TIMEOUT, cwd=tmp_path,
    )
    assert run.returncode == 0, f"translator exit {run.returncode} on {problem.name}:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    assert sas.stat().st_size > 0


def test_fast_downward_translates_the_export(ipc_domain, tmp_path):
    ex = export(ipc_domain.domain, ipc_domain.problems[:READER_PROBLEMS], tmp_path / "out")
    for _, _, target in ex.problems:
        fd_translate(ex.domain_file, target, tmp_path)


def test_fast_downward_translates_the_semantic_example(tmp_path):
    ex = export(TOOLUSE_DOMAIN, [TOOLUSE_PROBLEM], tmp_path / "out")
    fd_translate(ex.domain_file, ex.problems[0][2], tmp_path)


# -------------------------------------------------- the pddl package reads it --
#
# pddl 0.5 is stricter than the IPC in two ways the export cannot satisfy; each is
# recognised by a feature of the model (never by a domain's name), the rejection is
# checked to be exactly that one, and the rest of the file is checked to be accepted.
#
# 1. Cost functions with arguments (`(increase (total-cost) (travel-slow ?a ?b))`)
#    are IPC-2008 :action-costs, but pddl wants :numeric-fluents for them, and Fast
#    Downward rejects :numeric-fluents: no one file satisfies both.
# 2. parse_problem checks a goal's quantifiers, `or`, `imply` and `=` against an
#    empty set of requirements (the problem's own :requirements are not passed on),
#    so such a goal is rejected whatever the file declares.

_GOAL_FLAGS = {":existential-preconditions", ":universal-preconditions", ":disjunctive-preconditions", ":equality"}


def pddl_reads_domain(domain: m.Domain, path: Path) -> None:
    from pddl import parse_domain
    from pddl.exceptions import PDDLValidationError

    if not any(name.lower() != "total-cost" for name in domain.functions):
        parse_domain(path)
        return
    with pytest.raises(PDDLValidationError, match="numeric-fluents requirement is not specified"):
        parse_domain(path)
    text = path.read_text(encoding="utf-8")
    assert "(:requirements " in text
    patched = path.with_name("numeric-fluents-" + path.name)
    patched.write_text(text.replace("(:requirements ", "(:requirements :numeric-fluents ", 1), encoding="utf-8")
    parse_domain(patched)


def pddl_reads_problem(problem: m.Problem, path: Path) -> None:
    from pddl import parse_problem
    from pddl.exceptions import PDDLMissingRequirementError

    if not problem_features(problem) & _GOAL_FLAGS:
        parse_problem(path)
        return
    with pytest.raises(PDDLMissingRequirementError) as info:
        parse_problem(path)
    found = re.search(r"(:[a-z-]+) not found", str(info.value))
    assert found and found.group(1) in req.closure(problem.requirements), (
        f"pddl wants {found.group(1) if found else '?'}, which the exported problem does not declare"
    )
    # Everything but the goal is accepted.
    patched = path.with_name("trivial-goal-" + path.name)
    patched.write_text(problem_text(dataclasses.replace(problem, goal=m.TRUTH)), encoding="utf-8")
    parse_problem(patched)


def test_pddl_package_reads_the_export(ipc_domain, tmp_path):
    ex = export(ipc_domain.domain, ipc_domain.problems[:READER_PROBLEMS], tmp_path)
    pddl_reads_domain(ex.domain, ex.domain_file)
    for _, plain_p, target in ex.problems:
        pddl_reads_problem(plain_p, target)


def test_pddl_package_reads_the_semantic_example(tmp_path):
    from pddl import parse_domain, parse_problem

    ex = export(TOOLUSE_DOMAIN, [TOOLUSE_PROBLEM], tmp_path)
    parse_domain(ex.domain_file)
    parse_problem(ex.problems[0][2])


# --------------------------------------------------------------------- CLI --


def cli(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_cli_export_writes_two_files(tmp_path):
    out = tmp_path / "plain"
    result = cli("export", TOOLUSE_DOMAIN, TOOLUSE_PROBLEM, "--pddl", "-o", out)
    assert result.exit_code == exitcodes.OK, result.output
    assert sorted(p.name for p in out.iterdir()) == ["push-screwdriver.pddl", "tooluse.pddl"]
    task = load(out / "tooluse.pddl", out / "push-screwdriver.pddl")
    original = load(TOOLUSE_DOMAIN, TOOLUSE_PROBLEM)
    assert task.domain == plain_domain(original.domain)
    assert task.problem == plain_problem(original.problem, original.domain)
    assert result.stdout.count("wrote ") == 2


def test_cli_export_refuses_to_overwrite_its_input(tmp_path):
    domain = tmp_path / "tooluse.pddl"
    problem = tmp_path / "push-screwdriver.pddl"
    domain.write_bytes(TOOLUSE_DOMAIN.read_bytes())
    problem.write_bytes(TOOLUSE_PROBLEM.read_bytes())
    result = cli("export", domain, problem, "--pddl", "-o", tmp_path)
    assert result.exit_code == exitcodes.BAD_INPUT
    assert "refusing to overwrite an input file" in result.stderr
    assert domain.read_bytes() == TOOLUSE_DOMAIN.read_bytes()
    assert problem.read_bytes() == TOOLUSE_PROBLEM.read_bytes()


def test_cli_export_of_a_domain_alone_prints_it():
    result = cli("export", TOOLUSE_DOMAIN)
    assert result.exit_code == exitcodes.OK, result.output
    assert result.stdout == domain_text(plain_domain(load(TOOLUSE_DOMAIN).domain))
    assert ":semantics" not in result.stdout


def test_flags_of_unread_features_become_action_costs(tmp_path):
    # Declaring :fluents for action costs is common; Fast Downward rejects the flag.
    domain = tmp_path / "d.pddl"
    domain.write_text(
        "(define (domain d) (:requirements :fluents :durative-actions) (:predicates (p))"
        " (:functions (total-cost) - number)"
        " (:action a :parameters () :precondition (p) :effect (and (not (p)) (increase (total-cost) 1))))",
        encoding="utf-8",
    )
    problem = tmp_path / "p.pddl"
    problem.write_text("(define (problem p) (:domain d) (:init (p) (= (total-cost) 0)) (:goal (p)) (:metric minimize (total-cost)))")
    ex = export(domain, [problem], tmp_path / "out")
    assert ex.domain.requirements == (":action-costs",)
    fd_translate(ex.domain_file, ex.problems[0][2], tmp_path)
