"""Scenes the scenarios were not tuned on: other names, other positions, tools alike but for one dimension.

Each variant is written from a bundled problem by exact textual edits (every edit must apply exactly once,
so a change to the bundled scene fails here loudly rather than testing something else). The decisions must
follow from shapes, sizes and reach: renaming every object changes nothing but the names; moving a tool
changes only its grasp; a tool made too short, or too thick to pass the slot, is rejected with the geometric
reason and a tool that fits is chosen instead.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl.bt.xml import to_xml
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.semattach.interface import backend_for

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
PUSH = ROOT / "problems" / "push-screwdriver.pddl"

SCREWDRIVER = """    (body screwdriver
          :shape (compound (part (cylinder 0.016 0.100) :pose (0 0 0 0 1.5708 0))
                           (part (cylinder 0.003 0.150) :pose (0.125 0 0 0 1.5708 0)))
          :pose (0.60 -0.50 0.876 0 0 3.1416) :mass 0.1 :properties ((rigidity true)))
"""
BOOK_TOP = 0.860  # the screwdriver lies on the book


def _edit(text: str, edits: list[tuple[str, str]]) -> str:
    for old, new in edits:
        assert text.count(old) == 1, f"the bundled scene changed: {old!r} occurs {text.count(old)} times"
        text = text.replace(old, new)
    return text


def _driver(name: str, *, handle_radius: float = 0.016, shaft_length: float = 0.150,
            at: tuple[float, float, float] = (0.60, -0.50, 3.1416), support: float = BOOK_TOP) -> str:
    """A screwdriver-like body, a handle 0.100 long and a shaft Ø0.006 along its +x, lying at (x, y, yaw)
    on a surface `support` m high."""
    x, y, yaw = at
    return (f"    (body {name}\n"
            f"          :shape (compound (part (cylinder {handle_radius:.4f} 0.100) :pose (0 0 0 0 1.5708 0))\n"
            f"                           (part (cylinder 0.003 {shaft_length:.3f}) "
            f":pose ({0.05 + shaft_length / 2:.4f} 0 0 0 1.5708 0)))\n"
            f"          :pose ({x} {y} {support + handle_radius:.4f} 0 0 {yaw}) :mass 0.1 "
            f":properties ((rigidity true)))\n")


@functools.lru_cache(maxsize=None)
def _plan(path: str):
    task = load(DOMAIN, path)
    backend = backend_for(task.domain, task.problem, DOMAIN, path, False)
    return Expander(task.domain, task.problem, backend).solve(), backend.builtin


def _variant(tmp_path: Path, name: str, edits: list[tuple[str, str]]) -> str:
    path = tmp_path / f"{name}.pddl"
    path.write_text(_edit(PUSH.read_text(), edits))
    return str(path)


def _chosen(result) -> str:
    assert result.found, result.reason
    (action, (_, tool)), *_ = result.plan
    assert action == "augment"
    return tool


def test_renaming_every_object_changes_nothing_but_the_names(tmp_path):
    """Names carry no meaning: the tools renamed to opaque words (keeping their order) get the same tree."""
    renames = {"screwdriver": "item-c", "book": "item-a", "skillet": "item-d", "umbrella": "item-e",
               "can": "thing", "beyond": "spot"}
    text = PUSH.read_text()
    renamed = re.sub(r"\b(" + "|".join(renames) + r")\b", lambda m: renames[m.group(1)], text)
    path = tmp_path / "renamed.pddl"
    path.write_text(renamed)
    original, _ = _plan(str(PUSH))
    result, _ = _plan(str(path))
    expected = re.sub(r"\b(" + "|".join(renames) + r")\b", lambda m: renames[m.group(1)], to_xml(original.tree))
    assert to_xml(result.tree) == expected


def test_a_tool_moved_elsewhere_on_the_table_is_still_chosen_and_works(tmp_path):
    """The screwdriver lies elsewhere, on a shelf of its own on the other side and turned another way: the
    same decision, a new grasp, and the push succeeds in simulation."""
    shelf = "    (obstacle shelf :shape (box 0.14 0.14 0.08) :pose (0.62 0.28 0.79))\n"
    path = _variant(tmp_path, "moved", [(SCREWDRIVER, shelf + _driver("screwdriver", at=(0.64, 0.28, 2.9),
                                                                          support=0.83))])
    result, backend = _plan(path)
    assert _chosen(result) == "screwdriver"
    outcome = CliRunner().invoke(main, ["simulate", str(DOMAIN), path])
    assert outcome.exit_code == 0, outcome.output
    assert "goal (objectAtPose can beyond): holds" in outcome.output


def test_a_screwdriver_too_short_for_the_prototype_is_rejected_for_its_length(tmp_path):
    """The same screwdriver with a 2 cm shaft: 0.12 m long, less than the prototype's lever."""
    path = _variant(tmp_path, "short", [(SCREWDRIVER, _driver("screwdriver", shaft_length=0.02))])
    result, backend = _plan(path)
    assert not result.found or _chosen(result) != "screwdriver"
    notes = "\n".join(n for n in backend.notes if n.startswith("screwdriver for push"))
    assert "too short" in notes, notes


@pytest.mark.parametrize("radius, chosen", [(0.035, "driver-b"), (0.016, "driver-a")])
def test_of_two_look_alike_screwdrivers_the_one_whose_handle_passes_the_slot_is_chosen(tmp_path, radius, chosen):
    """Two screwdrivers differing in one dimension: a handle Ø0.07 m cannot pass the 0.05 m slot, Ø0.032
    can. driver-a is declared first (so the search meets it first): made thick, driver-b is chosen; made
    like driver-b, driver-a is — its handle is the only cause."""
    edits = [(SCREWDRIVER, _driver("driver-a", handle_radius=radius, at=(0.60, -0.455, 3.1416))
              + _driver("driver-b", at=(0.60, -0.545, 3.1416))),
             ("can screwdriver book", "can driver-a driver-b book")]
    path = _variant(tmp_path, "alike", edits)
    result, backend = _plan(path)
    assert _chosen(result) == chosen
    assert any(note.startswith("driver-a for push: grasp at") for note in backend.notes)  # it could be held
