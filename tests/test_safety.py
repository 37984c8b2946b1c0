"""Safety: no entity expansion from a URDF, no code from a domain file unless allowed, no stray file reads.

(a) A "billion laughs" URDF (a few hundred bytes whose entities expand to 3 GB) named by a scene is
    refused before any XML parser reads it: `affpddl check` exits 2 at once, in little memory, with
    `bomb.urdf:LINE:COL: error:` at its <!DOCTYPE; `RobotModel` refuses it too.
(b) A `python:` attachment is imported only with --allow-code: its module writes a marker file when
    imported, and the marker is there only after a run with the flag.
(c) The planner opens only the files it is given and the meshes (and URDF) they name, besides Python's
    own files, the installed packages, the affpddl package and the analysis cache's folder (affpddl.cache;
    with --no-cache not even that): every `open` the interpreter audits (sys.addaudithook) during `affpddl
    check` and `affpddl plan` on the bundled domains is recorded in a subprocess and checked.  (Files that compiled libraries open from C++, such as Pinocchio reading
    a URDF, are not audited by Python; the URDF is named by the scene or built in, either way allowed.)
"""

from __future__ import annotations

import json
import os
import resource
import site
import subprocess
import sys
import sysconfig
import tempfile
import textwrap
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

import affpddl
from affpddl import exitcodes
from affpddl.cli import main
from affpddl.diagnostics import DiagnosticError
from affpddl.frontend import load

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(affpddl.__file__).resolve().parent

# Runs `affpddl ARGS...` in this interpreter and writes what happened to a JSON file: the exit code,
# the peak resident size, and every path opened (with its mode) or listed, in order.
RUNNER = textwrap.dedent('''
    import json, resource, sys
    report = open(sys.argv[1], "w")
    audit = sys.argv[2] == "audit"
    seen = []
    def hook(event, args):
        if event == "open" and isinstance(args[0], (str, bytes)):
            path = args[0] if isinstance(args[0], str) else args[0].decode("utf-8", "replace")
            seen.append((path, args[1] or "", args[2] or 0))
        elif event in ("os.listdir", "os.scandir") and args and isinstance(args[0], (str, bytes)):
            seen.append((str(args[0]), "list", 0))
        elif event == "os.mkdir":
            seen.append((str(args[0]), "mkdir", 0))
    if audit:
        sys.addaudithook(hook)
    from affpddl.cli import main
    code = 0
    try:
        main(sys.argv[3:], prog_name="affpddl")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    done = list(seen)
    # the peak of this process's own memory (kB): /proc's VmHWM, of the memory map since exec; ru_maxrss would
    # also count the parent's peak (Linux carries it over exec, and subprocess forks a large pytest worker)
    try:
        peak = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
    except (OSError, StopIteration):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    json.dump({"code": code, "peak_kb": peak, "seen": done, "path": sys.path}, report)
    report.close()
''')


def run_cli(tmp_path: Path, *args: str, audit: bool = False, cwd: Path = ROOT, memory_gb: float = 4.0,
            timeout: float = 120, env: dict | None = None) -> tuple[dict, subprocess.CompletedProcess]:
    """`affpddl ARGS` in a subprocess of this interpreter (the venv's python), its address space
    capped at `memory_gb` so that a blow-up fails instead of filling the machine."""
    script = tmp_path / "run_affpddl.py"
    script.write_text(RUNNER, encoding="utf-8")
    report = tmp_path / f"report-{len(list(tmp_path.glob('report-*')))}.json"

    def cap() -> None:
        import resource

        limit = int(memory_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    proc = subprocess.run([sys.executable, str(script), str(report), "audit" if audit else "-", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=timeout, preexec_fn=cap,
                          env=None if env is None else {**os.environ, **env})
    assert report.is_file(), f"the run died before reporting (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
    return json.loads(report.read_text(encoding="utf-8")), proc


# ---------------------------------------------------------------------------- (a) billion laughs --

def billion_laughs(joint: str = "arm_joint", tip: str = "tip") -> str:
    """A URDF whose &lol9; expands to 10^9 copies of "lol"."""
    lines = ['<?xml version="1.0"?>', "<!DOCTYPE robot [", '  <!ENTITY lol "lol">']
    for i in range(2, 10):
        lines.append(f'  <!ENTITY lol{i} "' + f"&lol{i - 1 if i > 2 else ''};" * 10 + '">')
    lines += [
        "]>",
        '<robot name="&lol9;">',
        '  <link name="base_link"/>',
        '  <link name="arm_link"/>',
        f'  <joint name="{joint}" type="revolute"><parent link="base_link"/><child link="arm_link"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
        f'  <link name="{tip}"><inertial><mass value="&lol9;"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>',
        f'  <joint name="tip_joint" type="fixed"><parent link="arm_link"/><child link="{tip}"/></joint>',
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


ARM_DOMAIN = """(define (domain arm)
  (:requirements :strips :typing :semantics)
  (:types robot)
  (:predicates (ready ?r - robot))
  (:action go :parameters (?r - robot) :effect (ready ?r)))
"""

BOMB_PROBLEM = """(define (problem bomb)
  (:domain arm)
  (:objects r - robot)
  (:init)
  (:goal (ready r))
  (:scene
    (robot r :urdf "bomb.urdf" :arm (arm_joint) :end-effector tip)))
"""


@pytest.fixture
def bomb(tmp_path):
    (tmp_path / "bomb.urdf").write_text(billion_laughs(), encoding="utf-8")
    (tmp_path / "arm.pddl").write_text(ARM_DOMAIN, encoding="utf-8")
    (tmp_path / "bomb.pddl").write_text(BOMB_PROBLEM, encoding="utf-8")
    return tmp_path


def test_a_billion_laughs_urdf_in_a_scene_is_refused_at_once_in_little_memory(bomb):
    assert (bomb / "bomb.urdf").stat().st_size < 2000
    for command in ("check", "plan"):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        report, proc = run_cli(bomb, command, "arm.pddl", "bomb.pddl", cwd=bomb, memory_gb=4.0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the command's CPU time, not the machine's load
        seconds = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        assert report["code"] == exitcodes.BAD_INPUT, proc.stderr
        lines = proc.stderr.splitlines()
        assert lines[0] == (
            "bomb.urdf:2:1: error: this URDF file has a <!DOCTYPE ...> declaration; affpddl reads no DTD or entity "
            "declarations in a URDF (entities can expand without bound, as in a 'billion laughs' file): remove it"
        )
        assert lines[1:3] == ["    <!DOCTYPE robot [", "    ^~~~~~~~~"]
        assert "Traceback" not in proc.stderr
        assert seconds < 15  # a subprocess start and a scan; an expansion would take minutes
        assert report["peak_kb"] < 600 * 1024, f"{report['peak_kb'] / 1024:.0f} MB resident"


def test_the_robot_model_refuses_a_billion_laughs_urdf_before_pinocchio_reads_it(bomb):
    from affpddl.model.scene import Pose, Robot
    from affpddl.semattach.kinematics import RobotModel

    robot = Robot("r", None, "bomb.urdf", Pose(), (), ("arm_joint",), "tip")
    start = time.process_time()  # CPU time: a loaded machine does not change it
    with pytest.raises(DiagnosticError) as caught:
        RobotModel.from_scene(robot, bomb)
    assert time.process_time() - start < 1.0
    (diagnostic,) = caught.value.diagnostics
    assert diagnostic.headline().startswith(f"{bomb / 'bomb.urdf'}:2:1: error: this URDF file has a <!DOCTYPE")


def test_the_urdf_scan_passes_ordinary_files_and_finds_a_doctype_anywhere_in_the_prolog(tmp_path):
    from affpddl.model.urdf import scan_urdf
    from affpddl.semattach.kinematics import FETCH_URDF

    scan_urdf(FETCH_URDF)  # the built-in model
    ok = tmp_path / "ok.urdf"
    ok.write_text('<?xml version="1.0"?>\n<!-- no <!DOCTYPE here, only a comment -->\n<robot name="r">\n'
                  '  <!-- <!ENTITY x "y"> in a comment -->\n  <link name="a"/>\n</robot>\n', encoding="utf-8")
    scan_urdf(ok)
    late = tmp_path / "late.urdf"
    late.write_text('<?xml version="1.0"?>\n<!-- a comment -->\n\n  <!doctype robot SYSTEM "http://example.org/x.dtd">\n'
                    '<robot name="r"/>\n', encoding="utf-8")
    with pytest.raises(DiagnosticError) as caught:
        scan_urdf(late)
    assert caught.value.diagnostics[0].headline().startswith(f"{late}:4:3: error: this URDF file has a <!DOCTYPE")
    utf16 = tmp_path / "utf16.urdf"
    utf16.write_bytes(billion_laughs().encode("utf-16"))
    with pytest.raises(DiagnosticError):
        scan_urdf(utf16)
    with pytest.raises(DiagnosticError) as caught:
        scan_urdf(tmp_path / "missing.urdf")
    assert caught.value.diagnostics[0].headline() == f"{tmp_path / 'missing.urdf'}: error: cannot read the URDF file: No such file or directory"


# ---------------------------------------------------------------------------- (b) code in a domain --

CODE_DOMAIN = """(define (domain marker)
  (:requirements :strips :semantics)
  (:predicates (done) (ok))
  (:attachments (ok "python:{module}:ok"))
  (:action finish
    :parameters ()
    :precondition (ok)
    :effect (done)))
"""
CODE_PROBLEM = """(define (problem finish)
  (:domain marker)
  (:init)
  (:goal (done)))
"""
CODE_MODULE = """from pathlib import Path
Path(__file__).with_name("IMPORTED").write_text("imported")

def ok(args, state):
    Path(__file__).with_name("CALLED").write_text("called")
    return True
"""


def test_code_named_in_a_domain_runs_only_with_allow_code(tmp_path, monkeypatch):
    module = f"affpddl_marker_{os.getpid()}_{tmp_path.name.replace('-', '_')}"  # never imported before
    (tmp_path / f"{module}.py").write_text(CODE_MODULE, encoding="utf-8")
    (tmp_path / "marker.pddl").write_text(CODE_DOMAIN.format(module=module), encoding="utf-8")
    (tmp_path / "finish.pddl").write_text(CODE_PROBLEM, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))  # the import adds the domain's folder
    runner = CliRunner()
    files = ["marker.pddl", "finish.pddl"]
    message = ("marker.pddl:4:17: error: 'ok' is evaluated by Python code (python:{}:ok); run with --allow-code "
               "to let affpddl import it").format(module)

    for args in (["check", *files], ["export", "marker.pddl"], ["export", *files, "-o", "plain"]):
        result = runner.invoke(main, args)
        assert result.exit_code == exitcodes.OK, result.output
    for args in (["plan", *files], ["plan", *files, "--format", "json"], ["explain", *files]):
        result = runner.invoke(main, args)
        assert result.exit_code == exitcodes.BAD_INPUT, result.output
        assert result.stderr.splitlines()[0] == message
    assert not (tmp_path / "IMPORTED").exists() and not (tmp_path / "CALLED").exists()
    assert module not in sys.modules

    result = runner.invoke(main, ["plan", *files, "--allow-code", "--format", "plan"])
    assert result.exit_code == exitcodes.OK, result.output
    assert result.stdout == "(finish)\n; cost = 1 (unit cost)\n"
    assert (tmp_path / "IMPORTED").read_text() == "imported"
    assert (tmp_path / "CALLED").read_text() == "called"
    sys.modules.pop(module, None)


# ------------------------------------------------------------------------------- (c) files read --

def _roots() -> list[Path]:
    """Python's own files, the installed packages and the affpddl package."""
    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix, *site.getsitepackages(),
             site.getusersitepackages(), *sysconfig.get_paths().values(), str(PACKAGE)}
    roots = set()
    for p in paths:
        if p:
            roots.add(Path(p).resolve())
            roots.add(Path(os.path.abspath(p)))
    return sorted(roots)


def _named_files(domain: str, problem: str) -> set[Path]:
    """The given files and the meshes and URDF their scene names."""
    from affpddl.model import scene as sc

    named = {(ROOT / domain).resolve(), (ROOT / problem).resolve()}
    task = load(ROOT / domain, ROOT / problem)
    s = task.problem.scene
    if s is not None:
        def shapes(shape):
            if isinstance(shape, sc.Mesh):
                named.add(Path(shape.path).resolve())
            elif isinstance(shape, sc.Compound):
                for part in shape.parts:
                    shapes(part.shape)

        for entry in [*s.bodies.values(), *s.obstacles.values(), *s.regions.values()]:
            shapes(entry.shape)
        if s.robot is not None and s.robot.urdf:
            named.add(Path(s.robot.urdf).resolve())
    return named


def _under(path: Path, roots) -> bool:
    return any(path == r or r in path.parents for r in roots)


@pytest.mark.parametrize("command, no_cache", [("check", False), ("plan", False), ("plan", True)],
                         ids=["check", "plan", "plan-no-cache"])  # check builds no geometry: no --no-cache
@pytest.mark.parametrize("domain, problem", [
    ("domains/blocks.pddl", "problems/sussman.pddl"),
    ("domains/tooluse.pddl", "problems/push-screwdriver.pddl"),
])
def test_the_planner_reads_only_the_files_it_is_given(tmp_path, command, domain, problem, no_cache):
    # The files are read before the search (the scene's geometry when the backend is built); the
    # limit only bounds the test's time (exit 3 is fine).  The analysis cache is a fresh folder of this test's.
    cache_dir = (tmp_path / "analysis-cache").resolve()
    limit = ["--timeout", "60"] if command == "plan" else []  # far above a plan's few seconds, even on a loaded machine
    flags = ["--no-cache"] if no_cache else []
    report, proc = run_cli(tmp_path, command, domain, problem, *limit, *flags, audit=True,
                           env={"AFFPDDL_CACHE_DIR": str(cache_dir)})
    assert report["code"] in (exitcodes.OK, exitcodes.NO_PLAN, exitcodes.BAD_INPUT, exitcodes.LIMIT), (
        f"affpddl {command} ended with exit {report['code']}, so not every file it would read was seen:\n"
        f"{proc.stderr[-1500:]}")
    roots = _roots()
    named = _named_files(domain, problem)
    made: list[Path] = []  # folders and files the program created
    temp = Path(tempfile.gettempdir()).resolve()
    strays = []
    opened_named = set()
    in_cache = []
    search_path = {Path(os.path.abspath(ROOT / p)).resolve() for p in report["path"]}
    for raw, mode, flags in report["seen"]:
        path = Path(os.path.abspath(ROOT / raw)).resolve() if not os.path.isabs(raw) else Path(raw).resolve()
        if raw.startswith("/proc/self/") and not any(c in mode for c in "wxa+"):
            continue  # the process's own status (its start time, for --timeout)
        if _under(path, [cache_dir]):
            in_cache.append(path)
            continue
        if mode == "mkdir":
            made.append(path)
            continue
        if path in named:
            opened_named.add(path)
            continue
        if _under(path, roots) or _under(path, made):
            continue
        if mode == "list" and path in search_path:
            continue  # a folder of sys.path (the runner's own, too), which imports and importlib.metadata list
        writes = any(c in mode for c in "wxa+") or flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT)
        if writes and _under(path, [temp]) and not _under(path, [tmp_path.resolve()]):
            made.append(path)  # a temporary file the program makes (and may read back)
            continue
        strays.append(f"{mode or 'open'} {raw}")
    assert not strays, f"affpddl {command} opened files it was not given:\n  " + "\n  ".join(strays)
    assert opened_named >= {(ROOT / domain).resolve(), (ROOT / problem).resolve()}, "the given files were not read?"
    if no_cache:
        assert not in_cache and not cache_dir.exists(), in_cache
    else:  # the grammar's tables; the shape analyses and tool descriptors where there is geometry
        kinds = {p.name.split("-")[0] for p in cache_dir.iterdir()}
        assert kinds == ({"lalr"} if command == "check" or "blocks" in domain
                         else {"lalr", "parts", "union", "obb", "descriptor"})
