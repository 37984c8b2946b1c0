"""Lean imports: a command loads only the libraries its path needs.

`affpddl check` and a classical `affpddl plan` import none of the geometry, robot or physics libraries
(trimesh, SciPy, Pinocchio, coal, CoACD, manifold3d, PyBullet); each runs in a fresh interpreter and its
sys.modules is read at the end.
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
