"""`affpddl evaluate`: the grid's checks and expansion, a small grid end to end, the engines' failure handling.

- The bundled grid expands deterministically (two loads, the same bytes for every problem) and every
  generated problem checks (`affpddl check`'s loader: no error).
- Bad grids are `FILE:LINE:COL: error:` at the key or value at fault, exit 2, nothing written to OUT/.
- A 4-cell grid runs end to end on two local workers: a plan simulated, a rejection forced, perturbed
  starts; the records have the documented fields and the summary is what the records say.
- The Ray engine on a local Ray (`ray.init(num_cpus=2)`) gives the records the local engine gives.
- A worker killed in the middle of a trial is recorded as crashed, the other trials go on, and after an
  interruption (a torn last line) `--resume` runs only the missing trials.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl.cli import main
from affpddl.diagnostics import DiagnosticError
from affpddl.evaluate import report
from affpddl.evaluate.engines import LocalEngine
from affpddl.evaluate.grid import load_grid
from affpddl.evaluate.runner import evaluate, prepare, read_trials
from affpddl.frontend import load

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
BUNDLED = ROOT / "bench" / "grids" / "tooluse.toml"


def _grid(tmp_path: Path, body: str, name: str = "g.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'[grid]\ndomain = "{DOMAIN.as_posix()}"\n' + body, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------------------- expansion --
def test_bundled_grid_expands_deterministically_and_every_problem_checks():
    a, b = load_grid(BUNDLED), load_grid(BUNDLED)
    cells_a, cells_b = a.cells(), b.cells()
    assert len(cells_a) >= 200
    assert len({c.template.kind for c in cells_a}) >= 4
    assert [c.id for c in cells_a] == [c.id for c in cells_b]
    assert len({c.id for c in cells_a}) == len(cells_a)
    for ca, cb in zip(cells_a, cells_b):
        for k in range(a.perturbations + 1):
            assert ca.problem(k) == cb.problem(k)
    folder = Path(os.environ.get("TMPDIR", "/tmp"))
    for c in cells_a:
        for k in range(a.perturbations + 1):
            text = c.problem(k)
            assert "can" not in text.split("(define", 1)[1]  # names say nothing: obj-N, obs-N, pose-N
            path = folder / f"affpddl-eval-check-{os.getpid()}.pddl"
            path.write_text(text, encoding="utf-8")
            try:
                task = load(str(DOMAIN), str(path))
            finally:
                path.unlink()
            assert not [d for d in task.diagnostics if d.is_error], c.id


def test_perturbed_starts_move_tool_and_can_within_the_jitter():
    grid = load_grid(BUNDLED)
    cell = grid.cells()[0]
    base, moved = cell.problem(0), cell.problem(1)
    assert base != moved

    def poses(text):
        out = {}
        for line in text.splitlines():
            if "(body " in line:
                name = line.split("(body ")[1].split()[0]
                out[name] = None
            if ":pose (" in line and out and list(out.values())[-1] is None and "(part" not in line:
                out[list(out)[-1]] = [float(v) for v in line.split(":pose (")[1].split(")")[0].split()]
        return out

    p0, p1 = poses(base), poses(moved)
    for name in p0:
        dx, dy = p1[name][0] - p0[name][0], p1[name][1] - p0[name][1]
        assert 0 < max(abs(dx), abs(dy)) <= grid.jitter_position + 1e-9


# ----------------------------------------------------------------------------------------------- errors --
BAD = [
    ("unknown key", '[[family]]\nname = "s"\nkind = "stick"\nlength = 0.4\nwidht = 0.02\n'
                    '[[template]]\nname = "t"\nkind = "push-slot"\n', (7, 1), "unknown key 'widht'"),
    ("min > max", '[[family]]\nname = "s"\nkind = "stick"\nlength = { min = 0.6, max = 0.4 }\nwidth = 0.02\n'
                  '[[template]]\nname = "t"\nkind = "push-slot"\n', (6, 12), "range min 0.6 > max 0.4"),
    ("no members", '[[family]]\nname = "s"\nkind = "thesis"\nmember = []\n'
                   '[[template]]\nname = "t"\nkind = "push-slot"\n', (6, 10), "family 's' has no members"),
    ("missing mesh glob", '[[family]]\nname = "m"\nkind = "mesh"\nglob = "meshes/*.stl"\n'
                          '[[template]]\nname = "t"\nkind = "push-slot"\n', (6, 8), "no mesh file matches"),
    ("can inside an obstacle", '[[family]]\nname = "s"\nkind = "stick"\nlength = 0.4\nwidth = 0.02\n'
                               '[[template]]\nname = "t"\nkind = "pull-channel"\nchannel_width = 0.09\n'
                               'can_x = 0.92\ncan_y = 0.03\n', (13, 1), "the can starts inside an obstacle"),
]


@pytest.mark.parametrize("what,body,at,message", BAD, ids=[b[0] for b in BAD])
def test_bad_grid_is_a_positioned_error_and_nothing_runs(tmp_path, what, body, at, message):
    path = _grid(tmp_path, body)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["evaluate", str(path), "-o", str(out)])
    assert res.exit_code == 2, res.output
    first = res.output.splitlines()[0]
    assert first.startswith(f"{path}:{at[0]}:{at[1]}: error: "), first
    assert message in first
    assert "Traceback" not in res.output
    assert not (out / "trials.jsonl").exists()


def test_a_template_naming_an_unknown_family(tmp_path):
    path = _grid(tmp_path, '[[family]]\nname = "s"\nkind = "stick"\nlength = 0.4\nwidth = 0.02\n'
                           '[[template]]\nname = "t"\nkind = "push-slot"\nfamilies = ["s", "hooks"]\n')
    with pytest.raises(DiagnosticError) as err:
        load_grid(path)
    d = err.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (11, 18) and "no family named 'hooks'" in d.message


def test_not_toml_is_a_positioned_error(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text("[grid]\ndomain = \n", encoding="utf-8")
    res = CliRunner().invoke(main, ["evaluate", str(path), "-o", str(tmp_path / "o")])
    assert res.exit_code == 2 and res.output.startswith(f"{path}:2:") and "not valid TOML" in res.output


# ------------------------------------------------------------------------------------------ end to end --
SMALL = """perturbations = 1
deadline = 400
[[family]]
name = "stick"
kind = "stick"
length = 0.45
width = 0.02
[[family]]
name = "dowel"
kind = "dowel"
diameter = 0.06
length = 0.45
[[family]]
name = "hook"
kind = "l-hook"
shaft = 0.40
arm = 0.06
[[template]]
name = "push"
kind = "push-slot"
families = ["stick", "dowel"]
[[template]]
name = "pull"
kind = "pull-channel"
families = ["stick", "hook"]
"""


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("evaluate")
    grid = _grid(folder, SMALL)
    out = folder / "out"
    res = CliRunner().invoke(main, ["evaluate", str(grid), "-o", str(out), "--jobs", "2"])
    assert res.exit_code == 0, res.output
    return out, read_trials(out / "trials.jsonl")


def test_small_grid_end_to_end(small_run):
    out, records = small_run
    assert sorted(r["trial"] for r in records) == sorted(
        f"{c}/{k}" for c in ("push-0.stick-0.table.s0", "push-0.dowel-0.table.s0", "pull-0.stick-0.table.s0",
                             "pull-0.hook-0.table.s0") for k in (0, 1))
    for r in records:
        assert r["status"] == "done", r
        assert r["verdict"] in ("accepted", "rejected", "limit")
        assert len(r["scene_hash"]) == 16 and len(r["tool_hash"]) == 16
        assert (out / r["problem"]).is_file()
        assert {"parse", "geometry", "search", "total"} <= set(r["times"])
        assert r["exit_code"] in (0, 1, 3) and r["peak_rss_mb"] > 0
        if r["verdict"] == "accepted":
            assert r["sim"] is not None and isinstance(r["sim"]["success"], bool)
            assert r["chosen"]["tool"] in ("obj-1", "obj-2")
            assert (r["sim"]["failure"] is None) == r["sim"]["success"]
        elif r["verdict"] == "rejected":
            assert r["reason"] and r["sim"] is None
            assert (r["forced"] is not None) == (r["k"] == 0)
    by = {r["trial"]: r for r in records}
    # a straight stick has no hook: the pull rejects it for its shape, and the forced run has nothing to try
    stick_pull = by["pull-0.stick-0.table.s0/0"]
    assert stick_pull["verdict"] == "rejected" and stick_pull["reason"] == "shape:no-hook"
    assert stick_pull["forced"] == {"tried": False, "why": "no use of the needed kind (no hook)"}
    # the Ø0.06 dowel in the 0.05 m slot: rejected, and forced into the hand (the procedure ran in physics)
    dowel = by["push-0.dowel-0.table.s0/0"]
    assert dowel["verdict"] == "rejected" and dowel["forced"] is not None
    # the perturbed starts are other problems of the same cell
    assert by["push-0.stick-0.table.s0/1"]["scene_hash"] != by["push-0.stick-0.table.s0/0"]["scene_hash"]
    assert by["push-0.stick-0.table.s0/1"]["tool_hash"] == by["push-0.stick-0.table.s0/0"]["tool_hash"]


def test_small_grid_summary_is_what_the_records_say(small_run):
    out, records = small_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(report.summarise(records), sort_keys=True))
    nominal = [r for r in records if r["k"] == 0]
    a = summary["all"]
    assert a["cells"] == 4 and a["trials"] == 8
    assert a["accepted"] == sum(r["verdict"] == "accepted" for r in nominal)
    assert a["accepted_success"] == sum(r["verdict"] == "accepted" and r["sim"]["success"] for r in nominal)
    assert a["rejected"] == sum(r["verdict"] == "rejected" for r in nominal)
    assert set(summary["templates"]) == {"push", "pull"} and set(summary["families"]) == {"stick", "dowel", "hook"}
    assert "| template |" in (out / "summary.md").read_text()
    for name in ("heatmap-push.png", "heatmap-pull.png", "times.png"):
        assert (out / name).stat().st_size > 0


def test_an_out_folder_with_trials_is_refused_without_resume(small_run):
    out, _ = small_run
    res = CliRunner().invoke(main, ["evaluate", str(out / "grid.toml"), "-o", str(out)])
    assert res.exit_code == 2 and "--resume" in res.output


# -------------------------------------------------------------------------------------------- engines --
CHEAP = """[[family]]
name = "stick"
kind = "stick"
length = [0.40, 0.50]
width = 0.02
[[template]]
name = "pull"
kind = "pull-channel"
"""  # two cells, each a quick rejection (no hook: nothing to simulate or force)


def test_ray_engine_gives_the_local_records(tmp_path):
    # ray is in the test extra, so the suite as the README installs it runs this; without it, a stated skip
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'affpddl[ray]'")
    from affpddl.evaluate.engines import RayEngine

    grid = _grid(tmp_path, CHEAP)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        evaluate(grid, tmp_path / "ray", jobs=2, engine=RayEngine(None, 2))
    finally:
        ray.shutdown()
    evaluate(grid, tmp_path / "local", jobs=2)
    key = lambda r: (r["trial"], r["status"], r["verdict"], r["reason"], r["scene_hash"])  # noqa: E731
    a = sorted(map(key, read_trials(tmp_path / "ray" / "trials.jsonl")))
    b = sorted(map(key, read_trials(tmp_path / "local" / "trials.jsonl")))
    assert a == b and len(a) == 2 and all(x[1] == "done" for x in a)


def _kill_first_worker_after(seconds: float, killed: list) -> threading.Thread:
    """SIGKILL the first worker `seconds` after it is seen.  A worker is handed its first trial as it starts, and
    spawning and importing take longer than `seconds`, so the kill lands mid-trial however fast the machine."""
    def run():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            for child in multiprocessing.active_children():
                time.sleep(seconds)
                try:
                    os.kill(child.pid, signal.SIGKILL)
                except ProcessLookupError:  # gone already: look again
                    continue
                killed.append(child.pid)
                return
            time.sleep(0.01)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_a_killed_trial_is_recorded_and_the_run_resumes(tmp_path):
    grid = _grid(tmp_path, CHEAP)
    out = tmp_path / "out"
    killed: list = []
    thread = _kill_first_worker_after(0.5, killed)  # mid-trial: the worker is still importing or planning
    evaluate(grid, out, jobs=1)
    thread.join()
    records = read_trials(out / "trials.jsonl")
    assert killed and len(records) == 2
    crashed = [r for r in records if r["status"] == "crashed"]
    assert len(crashed) == 1 and "signal 9" in crashed[0]["detail"] and crashed[0]["exit_code"] == 70
    assert [r["status"] for r in records if r not in crashed] == ["done"]
    # an interrupted run: the last record torn in half; --resume runs only what is missing
    lines = (out / "trials.jsonl").read_text().splitlines()
    done = json.loads(lines[0])
    (out / "trials.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    res = CliRunner().invoke(main, ["evaluate", str(grid), "-o", str(out), "--resume", "--jobs", "1"])
    assert res.exit_code == 0, res.output
    after = read_trials(out / "trials.jsonl")
    assert sorted(r["trial"] for r in after) == sorted(r["trial"] for r in records)
    assert after[0] == done  # kept as it was
    assert json.loads((out / "summary.json").read_text())["all"]["trials"] == 2


def test_a_trial_past_the_deadline_is_stopped_and_recorded(tmp_path):
    grid = _grid(tmp_path, CHEAP)
    prepared = prepare(grid, tmp_path / "out")
    got = []
    LocalEngine(1).run(prepared.specs[:1], 0.5, got.append)  # 0.5 s: not even the imports finish
    assert [(r["trial"], r["status"], r["exit_code"]) for r in got] == [(prepared.specs[0].trial, "timeout", 3)]


def test_mesh_family_problems_refer_to_copies_in_out(tmp_path):
    import trimesh

    (tmp_path / "meshes").mkdir()
    for name, length in (("a.stl", 0.40), ("b.stl", 0.50)):
        mesh = trimesh.creation.box(extents=(length, 0.02, 0.02))
        mesh.apply_translation((length / 2, 0.0, 0.0))
        mesh.export(tmp_path / "meshes" / name)
    grid = _grid(tmp_path, '[[family]]\nname = "m"\nkind = "mesh"\nglob = "meshes/*.stl"\n'
                           '[[template]]\nname = "t"\nkind = "pull-channel"\n')
    prepared = prepare(grid, tmp_path / "out")
    assert [c.tool.label for c in prepared.cells] == ["m-0", "m-1"]
    assert len({c.tool.digest for c in prepared.cells}) == 2
    for spec in prepared.specs:
        text = Path(spec.problem).read_text()
        assert '(mesh "../meshes/' in text
        task = load(str(DOMAIN), spec.problem)
        assert not [d for d in task.diagnostics if d.is_error]
    assert len(list((tmp_path / "out" / "meshes").iterdir())) == 2


def test_a_tool_placed_on_a_stand_rests_there_in_physics(tmp_path):
    """The `stand` placement puts the stand under the tool's centre of mass: no tool of the bundled grid tips
    off it when the run starts (the long sticks, dowels and T-bars used to: their centre of mass lay beyond
    the stand's far edge, and the planner's plans were for a tool the simulation had already dropped)."""
    import math

    from affpddl.sim.world import SimWorld

    grid = load_grid(BUNDLED)
    seen, tilts = set(), {}
    for cell in grid.cells():
        if cell.placement != "stand" or cell.tool.label in seen:
            continue
        seen.add(cell.tool.label)
        path = tmp_path / cell.file_name(0)
        path.write_text(cell.problem(0), encoding="utf-8")
        scene = load(str(DOMAIN), str(path)).problem.scene
        with SimWorld.from_scene(scene, tmp_path) as sim:
            sim.settle(1.5)
            # how far each body's x axis (a tool's length) has turned from level; a body rolling about its
            # length (the umbrella's canopy is round) keeps it level
            tilts[cell.tool.label] = max(math.degrees(math.asin(min(1.0, abs(float(sim.body_pose(b)[2, 0])))))
                                         for b in scene.bodies)
    assert len(seen) >= 20
    tipped = {k: round(v, 1) for k, v in tilts.items() if v > 2.0}
    assert not tipped, tipped
