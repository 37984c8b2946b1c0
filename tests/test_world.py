"""The geometric world (affpddl.semattach.world): construction, collisions, sweeps, resting, line poses and the
errors of bad geometry.  Scenes are small problem texts read through affpddl.frontend.load, or the example
problem; every expected value is known from the construction."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from affpddl.frontend import load
from affpddl.model import scene as sc
from affpddl.semattach.kinematics import pose_matrix
from affpddl.semattach.world import CONTACT_TOL, GeometryError, World

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
EXAMPLE = ROOT / "tests" / "scenes" / "channel.pddl"
TABLE = "(obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))"  # top at z = 0.75


def problem(tmp_path: Path, entries: str, bodies=(), regions=(), name="p.pddl") -> Path:
    objs = " ".join(bodies)
    regs = " ".join(regions)
    text = f"""(define (problem t) (:domain tool-use)
  (:objects fetch - robot {objs + ' - physobj' if objs else ''} {regs + ' - pose' if regs else ''})
  (:init (robotHandEmpty fetch))
  (:goal (robotHandEmpty fetch))
  (:scene
    (robot fetch :model fetch :base (0 0 0))
    {entries}))
"""
    path = tmp_path / name
    path.write_text(text)
    return path


def scene_of(tmp_path: Path, entries: str, bodies=(), regions=(), name="p.pddl"):
    return load(DOMAIN, problem(tmp_path, entries, bodies, regions, name)).problem.scene


def world_of(tmp_path: Path, entries: str, bodies=(), regions=(), name="p.pddl", **kw) -> World:
    return World.from_scene(scene_of(tmp_path, entries, bodies, regions, name), **kw)


def at(pose: np.ndarray, x=None, y=None, z=None) -> np.ndarray:
    out = pose.copy()
    for i, v in enumerate((x, y, z)):
        if v is not None:
            out[i, 3] = v
    return out


def moved(pose: np.ndarray, dx=0.0, dy=0.0, dz=0.0) -> np.ndarray:
    out = pose.copy()
    out[:3, 3] += (dx, dy, dz)
    return out


@pytest.fixture(scope="module")
def example() -> World:
    return World.from_scene(load(DOMAIN, EXAMPLE).problem.scene)


# ------------------------------------------------------------------------------------------ construction --
def test_primitive_bodies_are_built_with_their_sizes(tmp_path):
    w = world_of(tmp_path, f"""{TABLE}
      (body b :shape (box 0.2 0.1 0.05) :pose (0.6 0 0.775))
      (body c :shape (cylinder 0.03 0.12) :pose (0.8 0 0.81))
      (body s :shape (sphere 0.04) :pose (1.0 0 0.79))
      (body k :shape (capsule 0.02 0.1) :pose (1.2 0 0.77 0 1.5707963267948966 0))""", ("b", "c", "s", "k"))
    assert w.bodies == ("b", "c", "s", "k") and w.obstacles == ("table",)
    expect = {"b": (0.2 * 0.1 * 0.05, (0.2, 0.1, 0.05)),
              "c": (math.pi * 0.03 ** 2 * 0.12, (0.06, 0.06, 0.12)),
              "s": (4 / 3 * math.pi * 0.04 ** 3, (0.08, 0.08, 0.08)),
              "k": (math.pi * 0.02 ** 2 * 0.1 + 4 / 3 * math.pi * 0.02 ** 3, (0.04, 0.04, 0.14))}
    for name, (volume, extents) in expect.items():
        s = w.solids[name]
        assert s.kind == "body" and s.mesh.is_watertight
        assert s.mesh.volume == pytest.approx(volume, rel=0.01), name
        assert np.allclose(s.mesh.extents, extents, rtol=0.01), name
        assert len(s.pieces) == 1
    assert w.solids["table"].kind == "obstacle" and w.solids["table"].mesh.volume == pytest.approx(1.2 * 1.2 * 0.75)
    # the capsule lies along x: its world extents are its length along x
    assert np.allclose(w.placed_mesh("k").extents, (0.14, 0.04, 0.04), rtol=0.01)
    assert np.allclose(w.placed_mesh("k").bounds.mean(axis=0), (1.2, 0, 0.77), atol=1e-6)
    assert all(not w.collides(n, w.solids[n].pose) for n in w.bodies)


def test_compound_is_unioned_watertight(tmp_path):
    w = world_of(tmp_path, f"""{TABLE}
      (body cross :shape (compound (part (box 0.2 0.05 0.05) :pose (0 0 0))
                                   (part (box 0.05 0.2 0.05) :pose (0 0 0)))
            :pose (0.6 0 0.775))""", ("cross",))
    s = w.solids["cross"]
    assert s.mesh.is_watertight and len(s.pieces) == 2
    assert s.mesh.volume == pytest.approx(2 * 0.2 * 0.05 * 0.05 - 0.05 ** 3, rel=1e-6)
    # the example's compounds: a screwdriver (touching cylinders) and a skillet (a disk and a handle)
    ex = World.from_scene(load(DOMAIN, EXAMPLE).problem.scene)
    sd = ex.solids["screwdriver"]
    assert sd.mesh.is_watertight
    assert sd.mesh.volume == pytest.approx(math.pi * (0.016 ** 2 * 0.1 + 0.003 ** 2 * 0.15), rel=0.01)
    assert np.allclose(ex.placed_mesh("screwdriver").bounds[:, 0], (0.57, 0.82), atol=1e-6)


@pytest.mark.parametrize("ext", ["stl", "obj", "glb"])
def test_mesh_files_lying_cylinder(tmp_path, ext):
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.2, sections=40)
    mesh.apply_transform(pose_matrix((0, 0, 0), (math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0)))  # axis x
    mesh.export(tmp_path / f"rod.{ext}")
    w = world_of(tmp_path, f"""{TABLE}
      (body rod :shape (mesh "rod.{ext}") :pose (0.7 0 0.78))
      (body rod2 :shape (mesh "rod.{ext}" :scale 2) :pose (0.7 0.3 0.81))""", ("rod", "rod2"))
    s = w.solids["rod"]
    assert s.mesh.is_watertight and len(s.pieces) == 1  # convex: one hull
    assert s.mesh.volume == pytest.approx(mesh.volume, rel=1e-6)
    assert np.allclose(w.placed_mesh("rod").bounds, [[0.6, -0.03, 0.75], [0.8, 0.03, 0.81]], atol=1e-3)
    assert w.solids["rod2"].mesh.volume == pytest.approx(8 * mesh.volume, rel=1e-6)
    assert w.support("rod", s.pose) == "table"
    assert w.is_rollable("rod", s.pose) and not w.is_slidable("rod", s.pose)  # a file, not a type name
    standing = pose_matrix((0.7, 0, 0.85), (math.cos(math.pi / 4), 0, -math.sin(math.pi / 4), 0))
    assert w.support("rod", standing) == "table"
    assert w.is_slidable("rod", standing) and not w.is_rollable("rod", standing)


def test_concave_mesh_is_decomposed(tmp_path):
    a = trimesh.creation.box((0.3, 0.04, 0.04))
    b = trimesh.creation.box((0.04, 0.12, 0.04))
    b.apply_translation((0.13, 0.08, 0))
    hook = trimesh.boolean.union([a, b], engine="manifold")
    hook.export(tmp_path / "hook.stl")
    w = world_of(tmp_path, f"""{TABLE}
      (body hook :shape (mesh "hook.stl") :pose (0.6 0 0.77))""", ("hook",))
    s = w.solids["hook"]
    assert len(s.pieces) >= 2
    assert s.mesh.volume == pytest.approx(hook.volume, rel=1e-6)
    pose = s.pose
    # a probe in the hook's inside corner is free of it; one in the bar is not
    w2 = world_of(tmp_path, f"""{TABLE}
      (body hook :shape (mesh "hook.stl") :pose (0.6 0 0.77))
      (body probe :shape (box 0.02 0.02 0.02) :pose (0.6 0.5 0.76))""", ("hook", "probe"))
    probe = w2.solids["probe"].pose
    assert not w2.collides("probe", at(probe, 0.6 + 0.05, 0.06, 0.77))
    assert w2.collides("probe", at(probe, 0.6, 0.0, 0.77))
    assert w.is_slidable("hook", pose) and not w.is_rollable("hook", pose)


# ------------------------------------------------------------------------------------ collide / depth --
BOXES = f"""{TABLE}
      (obstacle block :shape (box 0.1 0.1 0.1) :pose (0.5 0 0.8))
      (body cube :shape (box 0.1 0.1 0.1) :pose (0.8 0 0.8))"""


def test_box_box_collision_and_exact_depths(tmp_path):
    w = world_of(tmp_path, BOXES, ("cube",))
    cube = w.solids["cube"].pose
    assert not w.collides("cube", cube) and w.penetration("cube", cube) < 1e-9  # resting on the table: contact
    assert w.support("cube", cube) == "table"
    for overlap in (0.005, 0.02, 0.05):
        p = at(cube, x=0.6 - overlap)
        assert w.collides("cube", p)
        assert w.colliding("cube", p) == ["block"]
        assert w.penetration("cube", p) == pytest.approx(overlap, abs=1e-6)
        assert w.distance("cube", p, "block", w.solids["block"].pose) == pytest.approx(-overlap, abs=1e-6)
    touching = at(cube, x=0.6 - CONTACT_TOL / 2)  # overlapping by less than the contact tolerance
    assert not w.collides("cube", touching)
    assert w.penetration("cube", touching) == pytest.approx(CONTACT_TOL / 2, abs=1e-6)
    for gap in (0.001, 0.03):
        p = at(cube, x=0.6 + gap)
        assert not w.collides("cube", p) and w.penetration("cube", p) == 0.0
        assert w.distance("cube", p, "block", w.solids["block"].pose) == pytest.approx(gap, abs=1e-6)
    sunk = at(cube, z=0.8 - 0.01)  # 1 cm into the table
    assert w.collides("cube", sunk) and w.penetration("cube", sunk) == pytest.approx(0.01, abs=1e-6)
    assert not w.collides("cube", at(cube, x=0.55), ignore=("block",))
    # a rotated cube: 45 degrees about z puts a corner 0.05 * (sqrt 2 - 1) further out
    yaw = pose_matrix((0.55 + 0.05 * math.sqrt(2) - 0.01, 0, 0.8), (math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)))
    assert w.penetration("cube", yaw) == pytest.approx(0.01, abs=1e-6)


def test_bodies_collide_with_bodies_at_given_poses(tmp_path):
    w = world_of(tmp_path, f"""{TABLE}
      (body a :shape (box 0.1 0.1 0.1) :pose (0.5 0 0.8))
      (body b :shape (sphere 0.05) :pose (0.8 0 0.8))
      (body c :shape (sphere 0.05) :pose (0.8 0.08 0.8))""", ("a", "b", "c"))
    a, b = w.solids["a"].pose, w.solids["b"].pose
    assert not a.flags.writeable  # initial poses are shared by every query
    assert [(x, y, round(d, 6)) for x, y, d in w.initial_overlaps()] == [("b", "c", 0.02)]
    assert w.collides("b", b) and not w.collides("b", b, ignore=("c",))
    assert w.collides("b", at(b, x=0.58))
    assert w.penetration("b", at(b, x=0.58)) == pytest.approx(0.02, abs=1e-6)
    assert not w.collides("b", at(b, x=0.58), poses={"a": at(a, x=0.3)})
    assert w.collides("b", at(b, x=0.38), poses={"a": at(a, x=0.3)})
    assert not w.collides("b", at(b, x=0.58), ignore=("a",))
    assert w.penetration("b", at(b, x=0.58), ignore=("a",)) == 0.0


# -------------------------------------------------------------------------------------------- sweeps --
WALL = f"""{TABLE}
      (obstacle wall :shape (box 0.02 0.4 0.1) :pose (0.9 0 0.8))
      (body cube :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.8))
      (body can :shape (cylinder 0.04 0.1) :pose (0.6 0.5 0.8))"""


def test_sweep_free_and_blocked(tmp_path):
    w = world_of(tmp_path, WALL, ("cube", "can"))
    cube = w.solids["cube"].pose
    assert w.sweep_free("cube", cube, at(cube, x=0.8))  # stops short of the wall (0.89)
    assert not w.sweep_free("cube", cube, at(cube, x=1.2))  # through it
    assert w.first_blocker("cube", cube, at(cube, x=1.2)) == "wall"
    frac, who = w.sweep_contact("cube", cube, at(cube, x=1.2))
    assert who == "wall" and frac * 0.6 == pytest.approx(0.89 - 0.65 + CONTACT_TOL, abs=2e-4)
    assert w.first_blocker("cube", cube, at(cube, x=0.8)) is None
    assert w.sweep_free("cube", cube, cube) and w.sweep_free("can", w.solids["can"].pose, w.solids["can"].pose)
    assert not w.sweep_free("cube", at(cube, x=0.88), at(cube, x=0.88))  # no motion, but starting in the wall
    assert w.sweep_free("cube", cube, at(cube, x=1.2), ignore=("wall",))
    # past the wall's end (y = 0.2): the cube's near side at 1 cm beyond it is free, 1 cm inside it is blocked
    for clear, free in ((0.01, True), (-0.01, False)):
        y = 0.2 + 0.05 + clear
        assert w.sweep_free("cube", at(cube, y=y), at(cube, x=1.2, y=y)) is free
    can = w.solids["can"].pose
    for clear, free in ((0.01, True), (-0.01, False)):
        y = 0.2 + 0.04 + clear
        assert w.sweep_free("can", at(can, y=y), at(can, x=1.2, y=y)) is free
    # a diagonal line that clips the wall's corner
    assert not w.sweep_free("cube", at(cube, y=0.1), at(cube, x=1.2, y=0.4))
    # clearance: the table it slides on is exempt, the wall is not
    assert w.sweep_free("cube", cube, at(cube, x=0.8), clearance=0.02)
    assert not w.sweep_free("cube", cube, at(cube, x=0.8), clearance=0.05)
    # another body on the way, at its given pose
    assert not w.sweep_free("cube", cube, at(cube, y=0.6))
    assert w.first_blocker("cube", cube, at(cube, y=0.6)) == "can"
    assert w.sweep_free("cube", cube, at(cube, y=0.6), poses={"can": at(can, x=0.3)})


def test_example_can_leaves_the_channel_along_x_not_across(example):
    w = example
    can = w.solids["can"].pose
    assert w.support("can", can) == "table" and not w.collides("can", can)
    assert w.sweep_free("can", can, at(can, x=1.70))
    assert w.sweep_free("can", can, at(can, x=0.90))  # out of the robot-side mouth
    assert not w.sweep_free("can", can, at(can, y=0.3))
    assert w.first_blocker("can", can, at(can, y=0.3)) == "wall-left"
    assert w.first_blocker("can", can, at(can, y=-0.3)) == "wall-right"
    assert not w.sweep_free("can", can, at(can, x=1.7, y=0.2))


def _random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return pose_matrix((0, 0, 0), q / np.linalg.norm(q))


def test_sweeps_agree_with_dense_sampling(tmp_path):
    """Random translations of every primitive and a compound, in random orientations, among walls: the swept
    hull and 400 samples of the path agree except where the path grazes an obstacle within the sampling step
    plus the cylinder's circumscribed-prism inflation."""
    w = world_of(tmp_path, f"""{TABLE}
      (obstacle w1 :shape (box 0.02 0.3 0.1) :pose (0.8 0 0.85))
      (obstacle w2 :shape (box 0.3 0.02 0.12) :pose (1.1 0.2 0.86 0 0 0.6))
      (obstacle post :shape (cylinder 0.03 0.2) :pose (1.0 -0.2 0.85))
      (body b :shape (box 0.08 0.05 0.03) :pose (0.5 0 0.9))
      (body c :shape (cylinder 0.03 0.1) :pose (0.5 0.2 0.9))
      (body s :shape (sphere 0.03) :pose (0.5 0.4 0.9))
      (body k :shape (capsule 0.02 0.08) :pose (0.5 -0.2 0.9))
      (body t :shape (compound (part (box 0.1 0.02 0.02) :pose (0 0 0))
                               (part (cylinder 0.01 0.06) :pose (0.05 0 0 1.5707963 0 0)))
            :pose (0.5 -0.4 0.9))""", ("b", "c", "s", "k", "t"))
    rng = np.random.default_rng(7)
    names = ("b", "c", "s", "k", "t")
    samples = np.linspace(0.0, 1.0, 401)
    disagreements = blocked = trials = 0
    for trial in range(150):
        name = names[trial % len(names)]
        rot = _random_rotation(rng)
        start = rot.copy()
        start[:3, 3] = (rng.uniform(0.5, 1.4), rng.uniform(-0.4, 0.4), rng.uniform(0.83, 0.9))
        if w.collides(name, start):
            continue
        trials += 1
        end = start.copy()
        end[:3, 3] = (rng.uniform(0.5, 1.4), rng.uniform(-0.4, 0.4), rng.uniform(0.83, 0.9))
        length = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
        poses = [moved(start, *((end[:3, 3] - start[:3, 3]) * t)) for t in samples]
        sampled = any(w.collides(name, p) for p in poses)
        swept = not w.sweep_free(name, start, end)
        blocked += sampled
        if swept != sampled:
            # allowed only when the path grazes: its closest approach is within the band of the threshold
            closest = min(w.distance(name, p, o, w.solids[o].pose) for p in poses for o in w.solids if o != name)
            band = length / 400 + 0.0013 * 0.03 + 1e-4
            assert abs(closest + CONTACT_TOL) <= band, (name, trial, swept, sampled, closest)
            disagreements += 1
    print(f"{blocked} blocked, {disagreements} disagreements in {trials} trials")
    assert blocked > 30 and trials - blocked > 30  # the trials exercise both answers
    assert disagreements <= 3


# ---------------------------------------------------------------------------------- support / resting --
def test_support_slidable_rollable(tmp_path):
    w = world_of(tmp_path, f"""{TABLE}
      (body can :shape (cylinder 0.033 0.122) :pose (0.6 0 0.811))
      (body log :shape (cylinder 0.03 0.2) :pose (0.6 0.3 0.78 1.5707963267948966 0 0))
      (body ball :shape (sphere 0.04) :pose (0.8 0 0.79))
      (body cube :shape (box 0.1 0.1 0.1) :pose (1.0 0 0.8))
      (body book :shape (box 0.2 0.15 0.03) :pose (1.0 0 0.865))
      (body pill :shape (capsule 0.02 0.1) :pose (0.8 0.3 0.77 0 1.5707963267948966 0))""",
                 ("can", "log", "ball", "cube", "book", "pill"))
    P = {n: w.solids[n].pose for n in w.bodies}
    assert {n: w.support(n, P[n]) for n in w.bodies} == {
        "can": "table", "log": "table", "ball": "table", "cube": "table", "book": "cube", "pill": "table"}
    slid = {n: w.is_slidable(n, P[n]) for n in w.bodies}
    roll = {n: w.is_rollable(n, P[n]) for n in w.bodies}
    assert slid == {"can": True, "log": False, "ball": False, "cube": True, "book": True, "pill": False}
    assert roll == {"can": False, "log": True, "ball": True, "cube": False, "book": False, "pill": True}
    # floating: no support, not slidable
    assert w.support("cube", moved(P["cube"], dz=0.02)) is None
    assert not w.is_slidable("cube", moved(P["cube"], dz=0.02))
    assert w.support("cube", moved(P["cube"], dz=0.004)) == "table"  # within the default 5 mm
    # a cube balanced on an edge: supported, no patch
    edge = pose_matrix((0.6, -0.3, 0.75 + 0.05 * math.sqrt(2)), (math.cos(math.pi / 8), math.sin(math.pi / 8), 0, 0))
    assert w.support("cube", edge) == "table" and not w.is_slidable("cube", edge)
    # the book lying on the table, the cube moved away
    assert w.support("book", at(P["book"], x=0.4, z=0.765), poses={"cube": at(P["cube"], y=0.4)}) == "table"
    # a cylinder tilted 30 degrees off horizontal is not rolling
    tilt = pose_matrix((0.6, 0.3, 0.9), (math.cos(0.6), math.sin(0.6), 0, 0))
    assert not w.is_rollable("log", tilt)
    assert len(w.revolution_axes("ball")) == 3 and len(w.revolution_axes("cube")) == 0


def test_example_tools(example):
    w = example
    P = {n: w.solids[n].pose for n in w.bodies}
    assert {n: w.support(n, P[n]) for n in w.bodies} == dict.fromkeys(w.bodies, "table")
    assert {n: w.is_slidable(n, P[n]) for n in w.bodies} == {
        "can": True, "screwdriver": False, "book": True, "skillet": True, "umbrella": False}
    assert {n: w.is_rollable(n, P[n]) for n in w.bodies} == {
        "can": False, "screwdriver": True, "book": False, "skillet": False, "umbrella": True}


# ---------------------------------------------------------------------------------------- line poses --
def test_line_poses_example(example):
    w = example
    a = w.line_poses("can", "beyond", n=6)
    b = w.line_poses("can", "beyond", n=6)
    assert len(a) == 6 and all(np.array_equal(x, y) for x, y in zip(a, b))
    target = w.line_target("can", "beyond")
    assert w.regions["beyond"].contains(target[:3, 3])
    can = w.solids["can"].pose
    assert np.array_equal(a[0], can)  # the current pose already has a free line: it comes first
    for p in a:
        assert np.allclose(p[:3, :3], can[:3, :3]) and p[2, 3] == can[2, 3]
        assert not w.collides("can", p) and w.sweep_free("can", p, target)
        assert w.support("can", p) == "table"
    d = [np.linalg.norm(p[:2, 3] - can[:2, 3]) for p in a]
    assert d == sorted(d)


def test_line_poses_around_a_wall(tmp_path):
    w = world_of(tmp_path, f"""{TABLE}
      (obstacle wall :shape (box 0.02 0.3 0.1) :pose (0.9 0 0.8))
      (body cube :shape (box 0.08 0.08 0.08) :pose (0.6 0 0.79))
      (region goal :shape (box 0.1 0.1 0.1) :pose (1.2 0 0.79))""", ("cube",), ("goal",))
    cube = w.solids["cube"].pose
    target = w.line_target("cube", "goal")
    assert not w.sweep_free("cube", cube, target)
    poses = w.line_poses("cube", "goal", n=10, seed=3)
    assert len(poses) == 10
    for p in poses:
        assert not w.collides("cube", p) and w.sweep_free("cube", p, target)
        assert w.support("cube", p) == "table" and p[2, 3] == cube[2, 3]
        assert not np.array_equal(p, cube)
    again = w.line_poses("cube", "goal", n=10, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(poses, again))
    # ordered by a caller's score: the highest first; -inf drops a position
    score = lambda p: -abs(p[1] - 0.35) if p[0] < 1.0 else -math.inf  # noqa: E731
    ranked = w.line_poses("cube", "goal", n=5, reachable=score)
    assert len(ranked) == 5
    s = [score(p[:3, 3]) for p in ranked]
    assert s == sorted(s, reverse=True) and all(p[0, 3] < 1.0 for p in ranked)
    # nothing lands in a region the body cannot reach at its height
    w2 = world_of(tmp_path, f"""{TABLE}
      (body cube :shape (box 0.08 0.08 0.08) :pose (0.6 0 0.79))
      (region high :shape (box 0.1 0.1 0.02) :pose (1.2 0 1.2))""", ("cube",), ("high",))
    assert w2.line_poses("cube", "high") == []


# ---------------------------------------------------------------------------------------------- errors --
def _entry_error(scene, kind: str, name: str, **changes):
    """Replace one entry of a loaded scene (keeping its span) and build it."""
    table = getattr(scene, kind)
    entry = dataclasses.replace(table[name], **changes)
    scene = dataclasses.replace(scene, **{kind: {**table, name: entry}})
    with pytest.raises(GeometryError) as err:
        World.from_scene(scene)
    assert err.value.span is entry.span and entry.span is not None
    return err.value.message


def test_errors_bad_numbers(tmp_path):
    scene = scene_of(tmp_path, f"""{TABLE}
      (body cube :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.8))
      (region r :shape (box 0.1 0.1 0.1) :pose (0.6 0.3 0.8))""", ("cube",), ("r",))
    World.from_scene(scene)
    assert "pose of 'cube' is not finite" in _entry_error(scene, "bodies", "cube", pose=sc.Pose((math.nan, 0, 0.8)))
    assert "not finite" in _entry_error(scene, "obstacles", "table", pose=sc.Pose((1, 0, 0.375), (math.inf, 0, 0, 0)))
    assert "zero quaternion" in _entry_error(scene, "bodies", "cube", pose=sc.Pose((0.6, 0, 0.8), (0, 0, 0, 0)))
    assert "positive sizes" in _entry_error(scene, "bodies", "cube", shape=sc.Box((0.1, 0.0, 0.1)))
    assert "positive sizes" in _entry_error(scene, "bodies", "cube", shape=sc.Cylinder(-0.1, 0.1))
    assert "not finite" in _entry_error(scene, "bodies", "cube", shape=sc.Sphere(math.inf))
    assert "not finite" in _entry_error(scene, "regions", "r", shape=sc.Box((0.1, math.nan, 0.1)))
    part = sc.Part(sc.Box((0.1, 0.1, 0.1)), sc.Pose((0, math.nan, 0)))
    assert "part 1 of 'cube' is not finite" in _entry_error(scene, "bodies", "cube", shape=sc.Compound((part,)))


def test_errors_mesh_files(tmp_path):
    trimesh.creation.box((0.1, 0.1, 0.1)).export(tmp_path / "ok.stl")
    scene = scene_of(tmp_path, f"""{TABLE}
      (body m :shape (mesh "ok.stl") :pose (0.6 0 0.8))""", ("m",))
    World.from_scene(scene)

    def with_file(path: Path) -> str:
        return _entry_error(scene, "bodies", "m", shape=sc.Mesh(str(path)))

    assert "not found" in with_file(tmp_path / "missing.stl")
    (tmp_path / "empty.obj").write_text("# no geometry\n")
    assert "has no triangles" in with_file(tmp_path / "empty.obj")
    (tmp_path / "junk.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage" * 3)
    msg = with_file(tmp_path / "junk.glb")
    assert "cannot read mesh file" in msg or "has no triangles" in msg
    # a non-manifold edge: a fin shares an edge of the box with two of its faces
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    e = box.edges_unique[0]
    fin = trimesh.Trimesh(np.vstack([box.vertices, [[0.3, 0.3, 0.3]]]),
                          np.vstack([box.faces, [[e[0], e[1], 8]], [[e[1], e[0], 8]]]), process=False)
    fin.export(tmp_path / "fin.stl")
    msg = with_file(tmp_path / "fin.stl")
    assert "not watertight and cannot be repaired" in msg and "more than two triangles" in msg
    # a small hole is repaired: a box with one face missing
    top = np.nonzero(box.face_normals[:, 2] > 0.9)[0]
    open_box = trimesh.Trimesh(box.vertices, np.delete(box.faces, top, axis=0), process=False)
    assert not open_box.is_watertight
    open_box.export(tmp_path / "open.stl")
    repaired = World.from_scene(dataclasses.replace(scene, bodies={"m": dataclasses.replace(
        scene.bodies["m"], shape=sc.Mesh(str(tmp_path / "open.stl")))}))
    assert repaired.solids["m"].mesh.is_watertight
    assert repaired.solids["m"].mesh.volume == pytest.approx(0.001, rel=1e-6)
    # most of the surface missing: not repaired
    half = trimesh.Trimesh(box.vertices, box.faces[:4], process=False)
    half.export(tmp_path / "half.stl")
    assert "not watertight and cannot be repaired" in with_file(tmp_path / "half.stl")
    # over the face limit
    trimesh.creation.icosphere(subdivisions=3, radius=0.05).export(tmp_path / "ball.stl")
    ball = dataclasses.replace(scene, bodies={"m": dataclasses.replace(scene.bodies["m"],
                                                                       shape=sc.Mesh(str(tmp_path / "ball.stl")))})
    try:
        import fast_simplification  # noqa: F401
    except ImportError:
        with pytest.raises(GeometryError) as err:
            World.from_scene(ball, max_faces=500)
        assert "1280 faces, more than the limit of 500" in err.value.message
        assert err.value.span is scene.bodies["m"].span
    else:  # pragma: no cover - with the optional package the mesh is simplified
        assert len(World.from_scene(ball, max_faces=500).solids["m"].mesh.faces) <= 500


def test_errors_interpenetration_and_region_in_wall(tmp_path):
    with pytest.raises(GeometryError) as err:
        world_of(tmp_path, f"""{TABLE}
          (body cube :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.79))""", ("cube",), name="a.pddl")
    assert "body 'cube' starts inside obstacle 'table'" in err.value.message and "10.0 mm" in err.value.message
    assert err.value.span is not None and err.value.span.line == 8
    assert "a.pddl:8:" in str(err.value)
    world_of(tmp_path, f"""{TABLE}
      (body cube :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.799))""", ("cube",), name="b.pddl")  # 1 mm: contact
    entries = f"""{TABLE}
      (obstacle wall :shape (box 0.1 0.4 0.2) :pose (0.9 0 0.85))
      (body cube :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.8))
      (region r :shape (box 0.05 0.05 0.05) :pose (0.9 0.1 0.85))"""
    scene = scene_of(tmp_path, entries, ("cube",), ("r",), name="c.pddl")
    with pytest.raises(GeometryError) as err:
        World.from_scene(scene)
    assert err.value.message == "region 'r' lies entirely inside obstacle 'wall'; no object can be placed there"
    assert err.value.span is scene.regions["r"].span
    # half in the wall, or resting on the table top: fine
    World.from_scene(scene_of(tmp_path, entries.replace("(0.9 0.1 0.85)", "(0.95 0.1 0.85)"), ("cube",), ("r",),
                              name="d.pddl"))
    World.from_scene(scene_of(tmp_path, entries.replace("(0.9 0.1 0.85)", "(0.6 0.3 0.775)"), ("cube",), ("r",),
                              name="e.pddl"))


def test_regions_contain(tmp_path):
    trimesh.creation.icosphere(subdivisions=2, radius=0.1).export(tmp_path / "blob.stl")
    w = world_of(tmp_path, f"""{TABLE}
      (region b :shape (box 0.2 0.1 0.1) :pose (0.6 0 0.8 0 0 0.7853981633974483))
      (region c :shape (cylinder 0.05 0.2) :pose (0.9 0 0.8))
      (region m :shape (mesh "blob.stl") :pose (1.2 0 0.9))""", (), ("b", "c", "m"))
    b, c, m = w.regions["b"], w.regions["c"], w.regions["m"]
    assert np.allclose(b.centre, (0.6, 0, 0.8)) and b.contains((0.6, 0, 0.8))
    assert b.contains((0.6 + 0.09 / math.sqrt(2), 0.09 / math.sqrt(2), 0.8))  # along the rotated long axis
    assert not b.contains((0.69, 0, 0.8))
    assert c.contains((0.9, 0.049, 0.89)) and not c.contains((0.9, 0.051, 0.8))
    assert np.allclose(m.centre, (1.2, 0, 0.9), atol=1e-6)
    assert m.contains((1.2, 0, 0.9)) and m.contains((1.28, 0, 0.9)) and not m.contains((1.31, 0, 0.9))


def test_side_gaps_are_the_gaps_to_the_walls_on_either_side(tmp_path):
    """A 0.02 m bar in a 0.05 m slot between two boards, 3 mm off its middle: 12 mm to one board, 18 mm to the
    other; a wall ahead counts on neither side; beside nothing within reach on a side: inf."""
    import math

    world = world_of(tmp_path, """(obstacle left :shape (box 0.2 0.01 0.1) :pose (1.0 0.03 0.8))
    (obstacle right :shape (box 0.2 0.01 0.1) :pose (1.0 -0.03 0.8))
    (obstacle ahead :shape (box 0.01 0.2 0.1) :pose (1.2 0 0.8))
    (obstacle under :shape (box 0.4 0.4 0.7) :pose (1.0 0 0.35))
    (body bar :shape (box 0.3 0.02 0.02) :pose (1.0 0.003 0.8) :mass 0.1)""", bodies=["bar"])
    pose = np.eye(4)
    pose[:3, 3] = (1.0, 0.003, 0.8)
    left, right = world.side_gaps("bar", pose, (0.0, 1.0, 0.0))
    assert abs(left - 0.012) < 1e-6 and abs(right - 0.018) < 1e-6
    pose[:3, 3] = (0.7, 0.0, 0.8)  # out of the slot, beside nothing (the wall ahead and the block under far off)
    assert world.side_gaps("bar", pose, (0.0, 1.0, 0.0)) == (math.inf, math.inf)
