"""Working ends from geometry (affpddl.semattach.shapes.ends, docs/ends.md): flat faces at any direction, hooks
at any arm angle with their inner face, paired with grasps by `judge`; tools generated parametrically, in random
poses, with their vertices shuffled and jittered, their parts listed in another order."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from affpddl.semattach.gripper import FETCH_GRIPPER
from affpddl.semattach.judge import judge
from affpddl.semattach.prototype import Farthest, Prototype
from affpddl.semattach.shapes import describe_tool
from affpddl.semattach.shapes.ends import flat_faces, planar_faces
from affpddl.semattach.shapes.parts import union_primitives

sys.path.insert(0, str(Path(__file__).resolve().parent))
import shapes_fixtures as fx  # noqa: E402

X = np.array([1.0, 0.0, 0.0])


# ------------------------------------------------------------------------------------------ tool families
def stick(L, r):
    return [fx.cyl(r, (0, 0, 0), (L, 0, 0))]


def dowel(L, w):
    return [fx.box((L, w, w), (L / 2, 0, 0))]


def l_hook(opening, L=0.40, w=0.02, arm=0.09):
    """An L: the arm at `opening` degrees to the handle (< 90 barbed, > 90 open)."""
    return fx.l_hook(L, w, arm, 180.0 - opening)[0]


def t_bar(L=0.40, r=0.01, head=0.16, t=0.02, h=0.02):
    return fx.t_head(L, r, head, t, h)[0]


def rake(L=0.45, r=0.01, head=0.18, t=0.02, h=0.02, teeth=5, tooth=0.04):
    parts = t_bar(L, r, head, t, h)
    for y in np.linspace(-head / 2 + t / 2, head / 2 - t / 2, teeth):
        parts.append(fx.box((t, t * 0.6, tooth + h / 2), (L - t / 2, y, -tooth / 2)))
    return parts


def spatula(L=0.25, r=0.01, blade=0.10, width=0.045, thick=0.003):
    """A handle with a rounded end and a flat blade `thick` thick continuing it."""
    return [fx.capsule(r, (0, 0, 0), (L, 0, 0)), fx.box((blade + 0.01, width, thick), (L + blade / 2 - 0.005, 0, 0))]


def placed(prims, seed, jitter=0.0, shuffle=True):
    """The union in a random pose, its vertices and faces in a random order, jittered by `jitter` (m)."""
    mesh = union_primitives(prims)
    rng = np.random.default_rng(seed)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if shuffle:
        perm = rng.permutation(len(V))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(len(V))
        V, F = V[perm], inv[F][rng.permutation(len(F))]
    V = V + rng.normal(scale=jitter, size=V.shape) if jitter else V
    out = trimesh.Trimesh(V, F, process=False)
    out.apply_transform(T)
    return out, T


def _w(T, p):
    return (T @ np.r_[p, 1.0])[:3]


def _angle(a, b) -> float:
    return math.degrees(math.acos(float(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _flat_like(d, T, normal, centre=None, tol_deg=2.0, tol_m=0.003):
    """The descriptor's flat face with this canonical normal (and centre), or None."""
    n = T[:3, :3] @ np.asarray(normal, float)
    for f in d.flats:
        if _angle(f.normal, n) <= tol_deg and (centre is None or np.linalg.norm(np.subtract(f.centre, _w(T, centre)))
                                               <= tol_m):
            return f
    return None


# ------------------------------------------------------------------------------------------ faces
def test_a_tessellated_cylinder_has_no_faces_on_its_side():
    for sections in (16, 32, 64, 128):
        m = trimesh.creation.cylinder(0.02, 0.3, sections=sections)
        normals = [np.round(np.abs(f.normal), 6) for f in planar_faces(m)]
        assert len(normals) == 2 and all(n[2] == 1.0 for n in normals), sections


def test_a_box_has_six_faces_with_their_sizes():
    m = trimesh.creation.box((0.3, 0.04, 0.003))
    faces = planar_faces(m)
    assert len(faces) == 6
    assert sorted(round(f.area, 8) for f in faces) == sorted([0.04 * 0.003] * 2 + [0.3 * 0.003] * 2 +
                                                              [0.3 * 0.04] * 2)


# ------------------------------------------------------------------------------------------ families
@pytest.mark.parametrize("L,r", [(0.30, 0.008), (0.45, 0.012), (0.60, 0.02)])
@pytest.mark.parametrize("make", [stick, dowel])
def test_sticks_and_dowels_push_with_either_end(make, L, r):
    mesh, T = placed(make(L, 2 * r if make is dowel else r), seed=int(L * 100 + r * 1000), jitter=1e-4)
    d = describe_tool(mesh)
    ends = [f for f in d.flats if f.tilt < 5.0]
    assert len(ends) == 2 and not d.hooks
    for sign in (1, -1):
        f = _flat_like(d, T, sign * X, ((L if sign > 0 else 0.0), 0, 0))
        assert f is not None and f.reach == pytest.approx(L, abs=0.003)
    # a face along the side of a 0.30–0.60 m stick is at no extremity
    assert all(f.tilt < 5.0 for f in d.flats)


@pytest.mark.parametrize("opening", [30, 45, 60, 90, 120, 135, 150])
def test_l_hooks_at_any_angle(opening):
    a = math.radians(180.0 - opening)  # the arm's direction from the shaft's forward direction
    mesh, T = placed(l_hook(opening), seed=opening, jitter=1e-4)
    d = describe_tool(mesh)
    # the hook, its exact inner face facing the handle side of the arm, its opening angle
    hooks = [h for h in d.hooks if h.inner is not None and h.inner.planar]
    assert len(hooks) == 1, d.explain()
    h = hooks[0]
    assert h.opening == pytest.approx(opening, abs=2.0)
    assert _angle(h.inner.normal, T[:3, :3] @ np.array([-math.sin(a), math.cos(a), 0.0])) < 2.0
    # the back of the arm (its outer side) is a flat end, tilted |90 - opening| from the axis
    back = _flat_like(d, T, (math.sin(a), -math.cos(a), 0.0))
    head = 1 if np.dot(d.axis, T[:3, :3] @ X) > 0 else -1  # the descriptor's axis may point either way
    assert back is not None and back.sign == head and back.tilt == pytest.approx(abs(90 - opening), abs=2.0)
    # the handle's end is the other one
    assert _flat_like(d, T, -X, (0, 0, 0)) is not None


def test_a_bend_that_only_deflects_the_shaft_is_no_hook():
    mesh, _ = placed(l_hook(165, arm=0.12), seed=3)
    d = describe_tool(mesh)
    assert not d.hooks and "faces back" in d.explain()


@pytest.mark.parametrize("head", [0.12, 0.18])
def test_t_bar_and_rake(head):
    for make, L in ((t_bar, 0.40), (rake, 0.45)):
        mesh, T = placed(make(L=L, head=head), seed=int(head * 100), jitter=1e-4)
        d = describe_tool(mesh)
        front = _flat_like(d, T, X)
        assert front is not None and front.tilt < 2.0 and front.extents[0] >= head - 0.005, make.__name__
        assert _w(T, (L, 0, 0)) @ (T[:3, :3] @ X) == pytest.approx(np.dot(front.centre, T[:3, :3] @ X), abs=0.002)
        assert any(h.opening == pytest.approx(90, abs=5) for h in d.hooks), d.explain()


@pytest.mark.parametrize("width,thick", [(0.045, 0.003), (0.06, 0.004), (0.08, 0.003)])
def test_a_spatula_pushes_with_its_blade_edge(width, thick):
    L, blade = 0.25, 0.10
    mesh, T = placed(spatula(L, 0.01, blade, width, thick), seed=int(width * 1000), jitter=5e-5)
    d = describe_tool(mesh)
    edge = _flat_like(d, T, X, (L + blade, 0, 0))
    assert edge is not None and edge.tilt < 2.0
    assert edge.extents[0] == pytest.approx(width, abs=0.002) and edge.extents[1] == pytest.approx(thick, abs=0.001)
    assert _flat_like(d, T, -X) is None  # the handle's end is rounded
    assert not any(e.flat for e in d.ends)  # the thesis's predicate misses the 3 mm edge


def test_a_hammer_has_its_face_and_its_claw():
    mesh, T = placed(fx.hammer()[0], seed=11)
    d = describe_tool(mesh)
    face = _flat_like(d, T, (0, 1, 0), (0.31, 0.065, 0))  # the striking face, across the handle
    assert face is not None and face.tilt == pytest.approx(90, abs=2)
    assert _flat_like(d, T, -X, (0, 0, 0)) is not None
    assert d.hooks


# ------------------------------------------------------------------------------------------ invariance
@pytest.mark.parametrize("prims", [l_hook(60), spatula(), rake()], ids=["l60", "spatula", "rake"])
def test_ends_do_not_depend_on_part_order_or_vertex_order(prims):
    a = describe_tool(union_primitives(prims))
    m, T = placed(prims[::-1], seed=0, shuffle=True)
    b = describe_tool(m)

    def key(d, R=np.eye(3), t=np.zeros(3)):
        inv = R.T
        return sorted((round(f.tilt), tuple(np.round(inv @ (np.asarray(f.centre) - t), 3)),
                       tuple(np.round(inv @ np.asarray(f.normal), 2) + 0.0)) for f in d.flats)

    assert key(a) == key(b, T[:3, :3], T[:3, 3])
    # (how many convex parts carry a rake's teeth may change with the vertex order; the hooks they make do not)
    assert {round(h.opening) for h in a.hooks} == {round(h.opening) for h in b.hooks}


def test_flat_faces_are_found_from_the_surface_alone():
    """The same surface given as one mesh with no parts behind it (flat_faces needs no decomposition)."""
    m = union_primitives(spatula())
    f = flat_faces(m, X, np.zeros(3), 0.0, float(m.bounds[1][0]))
    assert [round(x.tilt) for x in f if x.tilt < 60] == [0]


# ------------------------------------------------------------------------------------------ judged uses
def _push_proto(dl=0.115, side=0.35) -> Prototype:
    """A push through a 0.097 m gap needing Δl (as the slot layouts do), with the side hold's own reach."""
    return Prototype(dl, 0.097, 0.0815, (1, -1, 0), "flat-end", Farthest(0, np.eye(4), 0.0, False), (), True, dl,
                     0.031, "capsule", 0.0, None, (), (), FETCH_GRIPPER, side_lever=side)


def test_the_spatula_is_held_by_its_handle_to_push_with_its_blade():
    L, blade = 0.25, 0.10
    mesh, T = placed(spatula(L, 0.01, blade), seed=5, shuffle=False)
    d = describe_tool(mesh)
    v = judge(d, _push_proto(), rigid=True, mesh=mesh)
    assert v.accepted, v.explain()
    on = [u for u in v.uses if u.hold == "end-on"]
    assert on and all(np.linalg.norm(np.subtract(u.point, _w(T, (L + blade, 0, 0)))) < 0.003 for u in on)
    assert all(np.linalg.norm(np.subtract(u.grasp_segment[0], _w(T, (0, 0, 0)))) < 0.003 for u in on)


@pytest.mark.parametrize("opening", [30, 60, 120, 150])
def test_a_bent_arm_pushes_with_its_back_held_by_the_handle(opening):
    a = math.radians(180.0 - opening)
    mesh, T = placed(l_hook(opening), seed=opening, shuffle=False)
    d = describe_tool(mesh)
    proto = _push_proto()
    v = judge(d, proto, rigid=True, mesh=mesh)
    n = T[:3, :3] @ np.array([math.sin(a), -math.cos(a), 0.0])
    backs = [u for u in v.uses if u.hold == "end-on" and _angle(u.direction, n) < 2.0]
    assert backs, v.explain()
    u = backs[0]
    # the reach along the push from the shortest-lever grasp is at least what the prototype asks
    g = np.asarray(u.grasp_segment[1])
    assert float((np.asarray(u.point) - g) @ n) >= proto.lever - 1e-6
    assert u.levers[1] >= u.need - 1e-9 and u.need != pytest.approx(proto.lever)  # the axial need, for the tilt


# ------------------------------------------------------------------------------------------ planning
SLOT = """(define (problem p{n})
  (:domain tool-use)
  (:objects fetch - robot  b1 b2 - physobj  r1 - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose b1 r1))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle o1 :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    (obstacle o2 :shape (box 0.01 0.225 0.25) :pose (0.92 0.1375 0.875))
    (obstacle o3 :shape (box 0.01 0.225 0.25) :pose (0.92 -0.1375 0.875))
    (obstacle o4 :shape (box 0.165 0.01 0.10) :pose (1.0075 0.055 0.80))
    (obstacle o5 :shape (box 0.165 0.01 0.10) :pose (1.0075 -0.055 0.80))
    (body b1 :shape (cylinder 0.033 0.122) :pose (1.05 0 0.811) :mass 0.3 :properties ((rigidity true)))
    (obstacle o6 :shape (box 0.16 0.20 0.08) :pose (0.64 -0.50 0.79))
    (obstacle o7 :shape (box 0.235 0.156 0.030) :pose (0.60 -0.50 0.845))
    (body b2 :shape {shape} :pose ({x} -0.50 {z} 0 0 0) :mass 0.1 :properties ((rigidity true)))
    (region r1 :shape (box 0.08 0.10 0.12) :pose (1.14 0 0.811))))
"""


def test_a_spatula_pushes_the_can_through_the_slot_with_its_blade(tmp_path):
    """The push-through-slot layout (problems/push-screwdriver.pddl) with a spatula lying on the stand, its
    rounded handle overhanging toward the robot: its only flat end is the blade's 3 mm edge.  The blade is 30 mm
    wide: a 45 mm blade lies in the 50 mm slot with 2.5 mm a side, less than the clearance the planner keeps
    around a held tool (motions.CLEARANCE), and the stroke the planner now checks whole (not only its end) puts
    the blade in the slot."""
    from click.testing import CliRunner

    from affpddl.cli import main

    L, blade, width, thick = 0.25, 0.10, 0.030, 0.003
    shape = (f"(compound (part (capsule 0.010 {L - 0.02}) :pose ({L / 2} 0 0 0 1.5708 0)) "
             f"(part (box {blade + 0.01} {width} {thick}) :pose ({L + blade / 2 - 0.005} 0 0)))")
    problem = tmp_path / "p1.pddl"
    problem.write_text(SLOT.format(n=1, shape=shape, x=0.42, z=0.871))
    domain = Path(__file__).resolve().parents[1] / "domains" / "tooluse.pddl"
    res = CliRunner().invoke(main, ["explain", str(domain), str(problem)])
    assert res.exit_code == 0, res.output
    assert "(augment fetch b2)" in res.output and "(push b1 r1 fetch)" in res.output
    # the contact the push is planned with: the blade's edge, in the tool's frame
    import re

    m = re.search(r"b2 for push: grasp at \(([-\d.]+), [-\d.]+, [-\d.]+\) \(\w+\), contact flat-end at "
                  r"\(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", res.output)
    assert m, res.output
    assert float(m.group(2)) == pytest.approx(L + blade, abs=0.003)
    assert abs(float(m.group(3))) < 0.003 and abs(float(m.group(4))) < 0.003
    assert float(m.group(1)) < L  # held by the handle


def test_an_axis_end_the_thesis_predicate_finds_flat_is_not_listed_twice():
    mesh, _ = placed(l_hook(90), seed=90, shuffle=False)
    d = describe_tool(mesh)
    v = judge(d, _push_proto(), rigid=True, mesh=mesh)
    labels = [u.reasons[0] for u in v.uses]
    assert any("flat end at" in r for r in labels)
    tilted = [u for u in v.uses if "flat face at" in u.reasons[0]]
    classic = [u for u in v.uses if "flat end at" in u.reasons[0]]
    assert not any(_angle(t.direction, c.direction) < 10 and t.sign == c.sign for t in tilted for c in classic)
