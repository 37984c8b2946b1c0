"""Bad geometry through the command line (issue 6): every case ends with its documented exit code and a first
stderr line `FILE:LINE:COL: error: ...` at the offending scene entry (or the offending number in it), never a
traceback, never a hang; or with a documented degradation and a warning at the entry.

The runs are in-process (click's CliRunner) with `--debug`, which makes an internal error print its traceback:
"no Traceback" and the exact exit code together mean no case is an unexpected exception.  pytest's `capfd` sees
what C++ code (urdfdom) writes on file descriptor 2 around CliRunner's capture; it must write nothing.  The
million-face mesh runs in a subprocess, for its time and its peak memory.  `simulate` and `render` build the same
geometric backend before their simulator, so their answers are the same as `plan`'s; a sample of the cases runs
through them to show it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = str(ROOT / "domains" / "tooluse.pddl")

ROBOT = "(robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))"
BODY = "(body can :shape (cylinder 0.033 0.122) :pose (0.6 0 0.811) :mass 0.3 :properties ((rigidity true)))"
REGION = "(region beyond :shape (box 0.05 0.05 0.05) :pose (0.6 -0.3 0.8))"
SCENE = """; a bad-geometry case: the goal holds at the start, so a sound scene plans at once (exit 0)
(define (problem bad)
  (:domain tool-use)
  (:objects fetch - robot
            can - physobj
            beyond - pose)
  (:init (robotHandEmpty fetch))
  (:goal (robotHandEmpty fetch))
  (:scene
    {robot}
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    (obstacle wall :shape (box 0.1 0.4 0.2) :pose (0.9 0.3 0.85))
    {body}
    {region}))
"""

URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base_link"/>
  <link name="arm_link"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="arm_joint" type="revolute"><parent link="base_link"/><child link="arm_link"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="arm_link"/><child link="tip"/></joint>
</robot>
"""
URDF_ROBOT = '(robot fetch :urdf "arm.urdf" :arm ({arm}) :end-effector {tip})'


def write_meshes(folder: Path) -> None:
    box = trimesh.creation.box((0.06, 0.06, 0.1))
    box.export(folder / "box.stl")
    top = np.nonzero(box.face_normals[:, 2] > 0.9)[0]
    trimesh.Trimesh(box.vertices, np.delete(box.faces, top, axis=0), process=False).export(folder / "open.stl")
    trimesh.Trimesh(box.vertices, box.faces[:4], process=False).export(folder / "half.stl")
    (folder / "empty.stl").write_bytes(b"")
    (folder / "empty.obj").write_text("# no geometry\n")
    (folder / "flat.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0.1 0.1 0\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    (folder / "nan.obj").write_text("v nan 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    (folder / "far.obj").write_text("v 1e300 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")


def mesh_body(file: str, extra: str = "") -> str:
    return BODY.replace("(cylinder 0.033 0.122)", f'(mesh "{file}"{extra})').replace("0.811", "0.8")


# name: (robot, body, region, urdf text or None, the mark the first line points at, message part, exit code)
CASES = {
    # NaN and infinite poses: refused by the scene reader at the number
    "nan-position": (ROBOT, BODY.replace("(0.6 0 0.811)", "(0.6 nan 0.811)"), REGION, None,
                     "nan 0.811", "error: expected a number, found 'nan'", 2),
    "inf-position": (ROBOT, BODY.replace("(0.6 0 0.811)", "(0.6 inf 0.811)"), REGION, None,
                     "inf 0.811", "error: expected a number, found 'inf'", 2),
    "overflowing-position": (ROBOT, BODY.replace("(0.6 0 0.811)", "(0.6 1e999 0.811)"), REGION, None,
                             "1e999", "error: '1e999' is not a finite number", 2),
    "nan-angle": (ROBOT, BODY.replace("(0.6 0 0.811)", "(0.6 0 0.811 0 nan 0)"), REGION, None,
                  "nan 0)", "error: expected a number, found 'nan'", 2),
    "nan-region": (ROBOT, BODY, REGION.replace("(0.6 -0.3 0.8)", "(0.6 -0.3 nan)"), None,
                   "nan)", "error: expected a number, found 'nan'", 2),
    "nan-base": (ROBOT.replace("(0 0 0)", "(0 nan 0)"), BODY, REGION, None,
                 "nan 0)", "error: expected a number, found 'nan'", 2),
    "zero-quaternion": (ROBOT, BODY.replace("(0.6 0 0.811)", "(0.6 0 0.811 0 0 0 0)"), REGION, None,
                        "(0.6 0 0.811 0 0 0 0)", "error: the quaternion of a pose must not be zero", 2),
    # finite but absurd: refused by the world at the entry (1e300 is finite; its products are not)
    "far-position": (ROBOT, BODY.replace("(0.6 0 0.811)", "(1e300 0 0.811)"), REGION, None,
                     "(body can", "error: the pose of 'can' lies beyond 10000 m of the origin", 2),
    "far-region": (ROBOT, BODY, REGION.replace("(0.6 -0.3 0.8)", "(0.6 -1e300 0.8)"), None,
                   "(region beyond", "error: the pose of region 'beyond' lies beyond 10000 m of the origin", 2),
    "far-base": (ROBOT.replace("(0 0 0)", "(1e300 0 0)"), BODY, REGION, None,
                 "(robot fetch", "error: the base pose of robot 'fetch' must be finite and within 10000 m", 2),
    # zero and negative sizes at the number; degenerate and absurd ones at the entry
    "zero-size": (ROBOT, BODY.replace("(cylinder 0.033 0.122)", "(cylinder 0 0.122)"), REGION, None,
                  "0 0.122", "error: a cylinder's sizes must be positive, not 0", 2),
    "negative-size": (ROBOT, BODY.replace("(cylinder 0.033 0.122)", "(box 0.1 -0.1 0.1)"), REGION, None,
                      "-0.1", "error: a box's sizes must be positive, not -0.1", 2),
    "negative-region-size": (ROBOT, BODY, REGION.replace("(box 0.05 0.05 0.05)", "(sphere -0.05)"), None,
                             "-0.05", "error: a sphere's sizes must be positive, not -0.05", 2),
    "zero-mesh-scale": (ROBOT, mesh_body("box.stl", " :scale 0"), REGION, None,
                        "0) :pose", "error: a mesh scale must be positive", 2),
    "tiny-size": (ROBOT, BODY.replace("(cylinder 0.033 0.122)", "(cylinder 1e-300 0.122)"), REGION, None,
                  "(body can", "error: the cylinder of 'can' needs sizes between 1e-06 m and 10000 m", 2),
    "huge-size": (ROBOT, BODY.replace("(cylinder 0.033 0.122)", "(cylinder 1e300 0.122)"), REGION, None,
                  "(body can", "error: the cylinder of 'can' needs sizes between 1e-06 m and 10000 m", 2),
    # mesh files
    "missing-mesh": (ROBOT, mesh_body("nope.stl"), REGION, None,
                     '"nope.stl"', "error: mesh file 'nope.stl' not found", 2),
    "missing-region-mesh": (ROBOT, BODY, REGION.replace("(box 0.05 0.05 0.05)", '(mesh "gone.obj")'), None,
                            '"gone.obj"', "error: mesh file 'gone.obj' not found", 2),
    "empty-stl": (ROBOT, mesh_body("empty.stl"), REGION, None,
                  "(body can", "empty.stl' has no triangles", 2),
    "empty-obj": (ROBOT, mesh_body("empty.obj"), REGION, None,
                  "(body can", "empty.obj' has no triangles", 2),
    "flat-mesh": (ROBOT, mesh_body("flat.obj"), REGION, None,
                  "(body can", "flat.obj' encloses no volume", 2),
    "nan-vertex": (ROBOT, mesh_body("nan.obj"), REGION, None,
                   "(body can", "nan.obj' has vertices that are not finite numbers", 2),
    "far-vertex": (ROBOT, mesh_body("far.obj"), REGION, None,
                   "(body can", "far.obj' has vertices 1e+300 m from its origin, beyond 10000 m", 2),
    "not-watertight": (ROBOT, mesh_body("half.stl"), REGION, None,
                       "(body can", "half.stl' is not watertight and cannot be repaired", 2),
    # a goal region inside a wall; a body inside an obstacle
    "region-in-wall": (ROBOT, BODY, REGION.replace("(0.6 -0.3 0.8)", "(0.9 0.3 0.85)"), None,
                       "(region beyond", "error: region 'beyond' lies entirely inside obstacle 'wall'", 2),
    "body-in-table": (ROBOT, BODY.replace("0.811", "0.74"), REGION, None,
                      "(body can", "error: body 'can' starts inside obstacle 'table'", 2),
    # robots: a URDF that does not parse, or does not fit the scene; the built-in model's joints
    "urdf-missing": ('(robot fetch :urdf "none.urdf" :arm (arm_joint) :end-effector tip)', BODY, REGION, None,
                     '"none.urdf"', "error: URDF file 'none.urdf' not found", 2),
    "urdf-not-xml": (URDF_ROBOT, BODY, REGION, "this is not XML\n",
                     "(robot fetch", "arm.urdf': not well-formed XML at line 1, column 1 (syntax error)", 2),
    "urdf-truncated": (URDF_ROBOT, BODY, REGION, URDF[:200],
                       "(robot fetch", "arm.urdf': not well-formed XML at line 5, column 3 (unclosed token)", 2),
    "urdf-empty": (URDF_ROBOT, BODY, REGION, "",
                   "(robot fetch", "arm.urdf': not well-formed XML at line 1, column 1 (no element found)", 2),
    "urdf-not-a-robot": (URDF_ROBOT, BODY, REGION, '<?xml version="1.0"?>\n<scene/>\n',
                         "(robot fetch", "arm.urdf': its root element is <scene>, not <robot>", 2),
    "urdf-bad-number": (URDF_ROBOT, BODY, REGION, URDF.replace('lower="-1"', 'lower="abc"'),
                        "(robot fetch", "arm.urdf': joint [arm_joint]: lower value (abc) is not a valid float", 2),
    "urdf-nan-collision": (URDF_ROBOT, BODY, REGION, URDF.replace('size="0.1 0.1 0.1"', 'size="nan 0.1 0.1"'),
                           "(robot fetch", "arm.urdf': urdfdom could not read all of it: Unable to parse component "
                                           "[nan]", 2),
    "urdf-missing-mesh": (URDF_ROBOT, BODY, REGION, URDF.replace('<box size="0.1 0.1 0.1"/>',
                                                                 '<mesh filename="nothere.stl"/>'),
                          "(robot fetch", "arm.urdf': Mesh nothere.stl could not be found", 2),
    "urdf-unknown-joint": (URDF_ROBOT.replace("({arm})", "(arm_jiont)"), BODY, REGION, URDF,
                           "(robot fetch", "arm.urdf': no joint named arm_jiont; did you mean 'arm_joint'?", 2),
    "urdf-unknown-tip": (URDF_ROBOT.replace("{tip}", "tpi"), BODY, REGION, URDF,
                         "(robot fetch", "arm.urdf': no link or frame named tpi", 2),
    "joint-beyond-limit": (ROBOT.replace("0.2)", "5)"), BODY, REGION, None,
                           "(robot fetch", "error: robot 'fetch' (the built-in model fetch): torso_lift_joint = 5.0 "
                                           "is outside its limits [0, 0.38615]", 2),
    "unknown-joint": (ROBOT.replace("torso_lift_joint", "torso_lifter"), BODY, REGION, None,
                      "(robot fetch", "no joint named torso_lifter; did you mean 'torso_lift_joint'?", 2),
}


def scene_file(folder: Path, name: str) -> Path:
    return write_scene(folder, name, *CASES[name][:4])


def write_scene(folder: Path, name: str, robot: str = ROBOT, body: str = BODY, region: str = REGION,
                urdf: str | None = None) -> Path:
    write_meshes(folder)
    if urdf is not None:
        (folder / "arm.urdf").write_text(urdf)
    path = folder / f"{name}.pddl"
    path.write_text(SCENE.format(robot=robot.format(arm="arm_joint", tip="tip"), body=body, region=region))
    return path


def position(path: Path, mark: str) -> tuple[int, int]:
    """LINE, COL (from 1) of the first occurrence of `mark` in the scene (the lines from :scene on)."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if "(:scene" in line)
    for i in range(start, len(lines)):
        col = lines[i].find(mark)
        if col >= 0:
            return i + 1, col + 1
    raise AssertionError(f"{mark!r} is not in {path}")


def invoke(*args: str):
    return CliRunner().invoke(main, ["--debug", *args])


def check_refused(result, capfd, path: Path, mark: str, message: str, code: int) -> None:
    line, col = position(path, mark)
    noise = capfd.readouterr().err  # what bypassed sys.stderr: C++ on fd 2
    assert result.exit_code == code, result.stderr
    assert "Traceback" not in result.output and "Traceback" not in result.stderr
    assert noise == "", noise
    first = result.stderr.splitlines()[0]
    assert first.startswith(f"{path}:{line}:{col}: error: "), first
    assert message in first, first
    assert result.stdout == ""


@pytest.mark.parametrize("name", list(CASES))
def test_plan_refuses_bad_geometry_at_its_entry(name, tmp_path, capfd):
    path = scene_file(tmp_path, name)
    _, _, _, _, mark, message, code = CASES[name]
    check_refused(invoke("plan", DOMAIN, str(path)), capfd, path, mark, message, code)


SAMPLE = ["nan-position", "zero-size", "far-position", "missing-mesh", "not-watertight", "region-in-wall",
          "urdf-not-xml", "urdf-nan-collision", "joint-beyond-limit"]


@pytest.mark.parametrize("command", ["explain", "simulate", "render"])
@pytest.mark.parametrize("name", SAMPLE)
def test_explain_simulate_and_render_refuse_it_the_same_way(command, name, tmp_path, capfd):
    path = scene_file(tmp_path, name)
    _, _, _, _, mark, message, code = CASES[name]
    extra = ["-o", str(tmp_path / "scene.png")] if command == "render" else []
    result = invoke(command, DOMAIN, str(path), *extra)
    check_refused(result, capfd, path, mark, message, code)
    assert not (tmp_path / "scene.png").exists()


def test_the_sound_scene_of_the_cases_plans(tmp_path, capfd):
    """The cases' base scene (and its URDF robot) is sound: each case fails by its one edit alone."""
    for path in (write_scene(tmp_path, "sound"),
                 write_scene(tmp_path, "sound-urdf", URDF_ROBOT, mesh_body("box.stl"), REGION, URDF)):
        result = invoke("plan", DOMAIN, str(path), "--format", "plan")
        assert result.exit_code == exitcodes.OK, result.stderr
        assert result.stdout == "; cost = 0 (unit cost)\n" and result.stderr == ""
        assert capfd.readouterr().err == ""


def test_a_mesh_with_a_hole_is_closed_with_a_warning(tmp_path, capfd):
    """The documented degradation: a hole of at most 20 % of the surface is closed, a warning at the entry."""
    path = write_scene(tmp_path, "open", body=mesh_body("open.stl"))
    result = invoke("plan", DOMAIN, str(path), "-o", str(tmp_path / "tree.xml"))
    assert result.exit_code == exitcodes.OK, result.stderr
    line, col = position(path, "(body can")
    assert result.stderr.splitlines()[0] == (
        f"{path}:{line}:{col}: warning: mesh file '{tmp_path / 'open.stl'}' is not watertight: its holes were closed "
        f"with 4 triangles (11.5% of the surface)")
    assert "Traceback" not in result.stderr and capfd.readouterr().err == ""
    assert "<root BTCPP_format=\"4\"" in (tmp_path / "tree.xml").read_text()


# ---------------------------------------------------------------------------------- a million faces --
# The peak is VmHWM, the high-water mark of this process image's memory: ru_maxrss would count the parent's size
# at the fork (Linux keeps it across exec), and this test's parent holds the million-face mesh.  The time is the
# process's CPU time (imports included), which a busy machine does not inflate as it does wall time.
RUNNER = textwrap.dedent('''
    import json, sys, time
    from affpddl.cli import main
    code = 0
    try:
        main(sys.argv[2:], prog_name="affpddl")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    status = open("/proc/self/status").read().split("VmHWM:")[1]
    json.dump({"code": code, "peak_kb": int(status.split()[0]), "cpu": time.process_time()}, open(sys.argv[1], "w"))
''')


def binary_stl(path: Path, mesh: trimesh.Trimesh) -> None:
    record = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(mesh.faces), dtype=record)
    data["normal"] = mesh.face_normals
    data["vertices"] = mesh.triangles
    with open(path, "wb") as f:
        f.write(b"a closed sphere".ljust(80, b" "))
        f.write(np.uint32(len(data)).tobytes())
        f.write(data.tobytes())


def obj_text(path: Path, mesh: trimesh.Trimesh) -> None:
    v = "\n".join("v " + " ".join(f"{c:.6f}" for c in row) for row in mesh.vertices)
    f = "\n".join(f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces)
    path.write_text(v + "\n" + f + "\n")


@pytest.mark.parametrize("fmt", ["stl", "obj"])
def test_a_million_faces_are_refused_at_once_in_little_memory(fmt, tmp_path, monkeypatch):
    """Without the optional fast-simplification, a mesh over MAX_FACES (200 000) is refused from its header (STL)
    or its face lines (OBJ), before trimesh loads it: about 1 s of CPU (the imports included) and the memory of
    any run, ~150 MB, where loading first took 10-12 s and 0.5-0.9 GB.  (With fast-simplification installed it would be simplified instead: the
    subprocess is made to find none.)"""
    sphere = trimesh.creation.icosphere(subdivisions=8 if fmt == "stl" else 7, radius=0.04)
    assert len(sphere.faces) == (1_310_720 if fmt == "stl" else 327_680)
    mesh = tmp_path / f"sphere.{fmt}"
    (binary_stl if fmt == "stl" else obj_text)(mesh, sphere)
    path = write_scene(tmp_path, "many", body=mesh_body(mesh.name))
    (tmp_path / "fast_simplification.py").write_text("raise ImportError('hidden by the test')\n")
    script = tmp_path / "run.py"
    script.write_text(RUNNER)
    report = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, str(script), str(report), "plan", DOMAIN, str(path)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    outcome = json.loads(report.read_text())
    assert outcome["code"] == exitcodes.BAD_INPUT, proc.stderr
    line, col = position(path, "(body can")
    assert proc.stderr.splitlines()[0] == (
        f"{path}:{line}:{col}: error: mesh file '{mesh}' has {len(sphere.faces)} faces, more than the limit of "
        f"200000; simplify it (or install fast-simplification to let affpddl do it)")
    assert "Traceback" not in proc.stderr
    assert outcome["cpu"] < 6, f"{outcome['cpu']:.1f} s of CPU"
    assert outcome["peak_kb"] < 400 * 1024, f"{outcome['peak_kb'] / 1024:.0f} MB resident"


@pytest.mark.parametrize("fmt", ["stl", "stl_ascii", "obj", "ply", "off", "glb"])
def test_the_face_limit_is_read_from_the_file_before_loading_it(fmt, tmp_path, monkeypatch):
    """STL (binary and ASCII), OBJ, PLY and OFF files over the limit are refused without trimesh loading them;
    another format (GLB) is loaded first, then refused the same way."""
    from affpddl.frontend import load
    from affpddl.semattach import meshes, world as w

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.04)  # 320 faces
    suffix = "stl" if fmt == "stl_ascii" else fmt
    mesh = tmp_path / f"ball.{suffix}"
    data = sphere.export(file_type=fmt)
    mesh.write_bytes(data.encode() if isinstance(data, str) else data)
    assert meshes._face_count(mesh) == (None if fmt == "glb" else 320)
    scene = load(DOMAIN, write_scene(tmp_path, "ball", body=mesh_body(mesh.name))).problem.scene
    loads = []
    real_load = trimesh.load
    monkeypatch.setattr(w.trimesh, "load", lambda *a, **k: loads.append(a) or real_load(*a, **k))
    monkeypatch.setattr(meshes, "_can_simplify", lambda: False)
    with pytest.raises(w.GeometryError) as err:
        w.World.from_scene(scene, max_faces=300)
    assert err.value.message.startswith(f"mesh file '{mesh}' has 320 faces, more than the limit of 300; simplify it")
    assert err.value.span is scene.bodies["can"].span
    assert len(loads) == (1 if fmt == "glb" else 0)
    assert len(w.World.from_scene(scene, max_faces=320).solids["can"].mesh.faces) == 320  # at the limit: kept
