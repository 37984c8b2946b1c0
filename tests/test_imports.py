"""Lean imports: a command loads only the libraries its path needs.

`affpddl check` and a classical `affpddl plan` import none of the geometry, robot or physics libraries
(trimesh, SciPy, Pinocchio, coal, CoACD, manifold3d, PyBullet); a semantic `affpddl plan` whose tools' shapes are
in the analysis cache imports neither CoACD nor PyBullet nor behaviortreepy.  Each runs in a fresh interpreter and
its sys.modules is read at the end.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("trimesh", "scipy", "pinocchio", "coal", "hppfcl", "coacd", "manifold3d", "pybullet", "PIL", "behaviortreepy")

PROBE = """
import json, sys
from affpddl.cli import main
try:
    main(sys.argv[2:], prog_name="affpddl")
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "modules": sorted({m.split(".")[0] for m in sys.modules})}), file=open(sys.argv[1], "w"))
"""


@pytest.mark.parametrize("args", [
    ["check", "domains/tooluse.pddl", "problems/push-screwdriver.pddl"],
    ["check", "domains/blocks.pddl", "problems/sussman.pddl"],
    ["plan", "domains/blocks.pddl", "problems/sussman.pddl", "--format", "plan"],
], ids=["check-tooluse", "check-blocks", "plan-blocks"])
def test_check_and_classical_planning_import_no_heavy_library(tmp_path, args):
    report = tmp_path / "modules.json"
    proc = subprocess.run([sys.executable, "-c", PROBE, str(report), *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    data = json.loads(report.read_text())
    assert data["code"] in (0, None), proc.stderr
    loaded = sorted(set(HEAVY) & set(data["modules"]))
    assert not loaded, f"affpddl {args[0]} imported {loaded}"


# A semantic plan needs the robot model (Pinocchio, coal) and the meshes (trimesh, which loads SciPy, manifold3d and
# Pillow's image module itself); with the tools' shapes in the analysis cache it needs no convex decomposition
# (CoACD), no physics (PyBullet) and no tree engine (behaviortreepy).
NOT_FOR_A_WARM_PLAN = ("coacd", "pybullet", "behaviortreepy")


def test_a_semantic_plan_with_its_shapes_cached_imports_no_decomposition_physics_or_tree_engine(tmp_path):
    import os

    env = dict(os.environ, AFFPDDL_CACHE_DIR=str(tmp_path / "cache"))
    args = ["plan", "domains/tooluse.pddl", "problems/push-screwdriver.pddl", "-o", str(tmp_path / "tree.xml")]
    runs = []
    for k in range(2):  # the first fills the cache, the second reads it
        report = tmp_path / f"modules-{k}.json"
        proc = subprocess.run([sys.executable, "-c", PROBE, str(report), *args], cwd=ROOT, capture_output=True,
                              text=True, timeout=600, env=env)
        data = json.loads(report.read_text())
        assert data["code"] in (0, None), proc.stderr
        runs.append(set(data["modules"]))
    assert "coacd" in runs[0], "the first run analysed no shape: the cache was not empty"
    assert {"pinocchio", "trimesh"} <= runs[1]
    loaded = sorted(set(NOT_FOR_A_WARM_PLAN) & runs[1])
    assert not loaded, f"a warm semantic plan imported {loaded}"
