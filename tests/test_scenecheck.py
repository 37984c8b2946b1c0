"""`affpddl check --geometry`: every geometric fault of a scene, without planning (affpddl/semattach/scenecheck.py).

The cases are tests/errors/geometry/NAME.pddl with NAME.expected, the first line the command prints, as in
tests/errors/ (the first line of a case names its domain); the command runs in tests/errors/geometry/.  Each
case holds one fault (a unit fault may bring the overlap it causes); multi/several.pddl holds four, all
reported in one run.  The bundled scenes are sound.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main

ROOT = Path(__file__).resolve().parents[1]
CASES_DIR = ROOT / "tests" / "errors" / "geometry"
CASES = sorted(p.name for p in CASES_DIR.glob("*.pddl"))
DOMAIN_LINE = re.compile(r";\s*domain:\s*(\S+)")
HEADLINE = re.compile(r"(?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<severity>error|warning): ")


def _check(folder: Path, name: str, monkeypatch):
    monkeypatch.chdir(folder)
    domain = DOMAIN_LINE.match((folder / name).read_text().splitlines()[0]).group(1)
    return CliRunner().invoke(main, ["check", domain, name, "--geometry"])


def test_every_kind_of_fault_has_a_case():
    assert {"body-floating.pddl", "body-inside-obstacle.pddl", "joint-outside-limits.pddl", "joint-unknown.pddl",
            "region-inside-wall.pddl", "millimetres.pddl", "inches.pddl"} <= set(CASES)
    assert sorted(p.name for p in CASES_DIR.glob("*.expected")) == [c.removesuffix(".pddl") + ".expected" for c in CASES]


@pytest.mark.parametrize("name", CASES)
def test_first_geometric_fault(name, monkeypatch):
    (expected,) = (CASES_DIR / name).with_suffix(".expected").read_text().splitlines()
    result = _check(CASES_DIR, name, monkeypatch)
    assert result.exit_code == exitcodes.BAD_INPUT, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert lines[0] == expected
    # every line is a diagnostic of the case's file, its source line, its caret, or the count
    for k, line in enumerate(lines):
        head = HEADLINE.match(line)
        if head:
            assert head["file"] == name and head["severity"] == "error"
            source = (CASES_DIR / name).read_text().splitlines()[int(head["line"]) - 1]
            assert lines[k + 1] == "    " + source
            assert lines[k + 2].strip().startswith("^")
    assert all(HEADLINE.match(l) or l.startswith("    ") or re.fullmatch(r"\d+ errors", l) for l in lines), lines


def test_every_fault_of_a_scene_is_reported_in_one_run(monkeypatch):
    result = _check(CASES_DIR / "multi", "several.pddl", monkeypatch)
    assert result.exit_code == exitcodes.BAD_INPUT, result.output
    heads = [l for l in result.stderr.splitlines() if HEADLINE.match(l)]
    assert [h.split(": error: ")[0] for h in heads] == [f"several.pddl:{n}:5" for n in (9, 12, 13, 14)]
    assert "no joint named torso_lift_joinr; did you mean 'torso_lift_joint'?" in heads[0]
    assert "body 'can' starts inside obstacle 'wall'" in heads[1]
    assert "body 'box' floats 0.225 m above obstacle 'table'" in heads[2]
    assert "region 'goal' lies entirely inside obstacle 'wall'" in heads[3]
    assert result.stderr.splitlines()[-1] == "4 errors"


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "problems").glob("*.pddl") if "(:scene" in p.read_text()))
def test_the_bundled_scenes_are_sound(name):
    result = CliRunner().invoke(main, ["check", str(ROOT / "domains" / "tooluse.pddl"),
                                       str(ROOT / "problems" / f"{name}.pddl"), "--geometry"])
    assert result.exit_code == 0, result.output
    assert result.stderr == "" and result.stdout.endswith("; the scene's geometry is sound\n")


def test_geometry_needs_a_scene():
    result = CliRunner().invoke(main, ["check", str(ROOT / "domains" / "blocks.pddl"), "--geometry"])
    assert result.exit_code == exitcodes.BAD_INPUT
    assert "--geometry needs a PROBLEM with a (:scene ...)" in result.stderr
