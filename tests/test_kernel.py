"""The compiled kinematics (kinematics/_ik.c behind kinematics.dls) against Pinocchio and the Python path.

FK and Jacobian of the packed chain equal Pinocchio's on random configurations; the IK answers of both paths,
through `dls` itself and the code's own entry points (RobotModel.ik, the Solver), agree on many random targets,
reachable and not: the same verdict, the same iterations, the joints to 1e-9.  The compiled path must be built (`pip install
-e .`, or `python setup.py build_ext --inplace` in a checkout): without it these tests fail rather than skip.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pinocchio as pin
import pytest

from affpddl.semattach.kinematics import RobotModel, broadphase, ik
from affpddl.semattach.kinematics import chain as kchain
from affpddl.semattach.kinematics import dls as kdls

TORSO = 0.2


def _built() -> None:
    assert kchain._ik is not None, ("the compiled kinematics (affpddl.semattach.kinematics._ik) are not built: "
                                    "`pip install -e .` or `python setup.py build_ext --inplace`")


@pytest.fixture(scope="module")
def fetch():
    return RobotModel.fetch(torso=TORSO)


@pytest.fixture
def python_path():
    """A context switch: inside `with python_path():` the Python path (as AFFPDDL_NO_NATIVE=1 makes it)."""
    return kdls.python_path


def _targets(robot: RobotModel, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Half reachable (FK of random configurations), half random poses around the arm (most unreachable)."""
    out = []
    for k in range(n):
        if k % 2 == 0:
            out.append(robot.fk(robot.random_configuration(rng)))
        else:
            T = np.eye(4)
            T[:3, :3] = pin.exp3(rng.normal(size=3))
            T[:3, 3] = robot.base[:3, 3] + rng.uniform([-0.2, -1.0, 0.2], [1.3, 1.0, 1.6])
            out.append(T)
    return out


def test_fk_and_jacobian_equal_pinocchios(fetch):
    _built()
    rng = np.random.default_rng(7)
    data = fetch.model.createData()
    frames = (fetch.ee_frame, fetch.model.getFrameId("gripper_tip_link"), fetch.model.getFrameId("wrist_flex_link"))
    for frame in frames:
        ch = kchain.chain(fetch.model, frame)
        assert ch.packed is not None
        for _ in range(300):
            q = fetch.random_configuration(rng)
            J = pin.computeFrameJacobian(fetch.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(ch.fk(q), data.oMf[frame].homogeneous, atol=1e-9, rtol=0)
            np.testing.assert_allclose(ch.jacobian(q), J, atol=1e-9, rtol=0)


def _chain_model():
    """A hand-built arm of every joint kind the chain holds: aligned and unaligned revolute joints, an unbounded
    one, and aligned and unaligned prismatic joints, with a tool frame off the last."""
    model = pin.Model()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    joints = [pin.JointModelRZ(), pin.JointModelPX(), pin.JointModelRevoluteUnaligned(*axis),
              pin.JointModelRUBY(), pin.JointModelPrismaticUnaligned(*axis[::-1]), pin.JointModelRX()]
    parent = 0
    rng = np.random.default_rng(3)
    for k, j in enumerate(joints):
        M = pin.SE3(pin.exp3(rng.normal(size=3) * 0.5), rng.uniform(-0.3, 0.3, 3))
        lo, hi = np.full(j.nq, -1.5), np.full(j.nq, 1.5)
        parent = model.addJoint(parent, j, M, f"j{k}", np.full(j.nv, 10.0), np.full(j.nv, 10.0), lo, hi)
    model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(pin.exp3(np.array([0.1, 0.2, 0.3])), np.array([0.1, 0, 0.05])),
                             pin.FrameType.OP_FRAME))
    return model


def test_every_joint_kind_of_a_chain_equals_pinocchio():
    _built()
    model = _chain_model()
    data = model.createData()
    fid = model.getFrameId("tool")
    ch = kchain.chain(model, fid)
    assert ch.packed is not None
    for _ in range(200):
        q = pin.randomConfiguration(model, np.full(model.nq, -1.5), np.full(model.nq, 1.5))
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(ch.fk(q), data.oMf[fid].homogeneous, atol=1e-9, rtol=0)
        np.testing.assert_allclose(ch.jacobian(q), J, atol=1e-9, rtol=0)


def test_a_joint_the_chain_cannot_hold_leaves_the_python_path():
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    j = model.addJoint(j, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])), "elbow")
    model.addFrame(pin.Frame("tool", j, 0, pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    fid = model.getFrameId("tool")
    assert kchain.chain(model, fid).packed is None
    data = model.createData()
    r = kdls.dls(model, data, fid, pin.neutral(model), np.array([0.1, 0.1, 0.3]), np.eye(3), mode="position",
                 stall=True, limits="angles")
    assert r.converged and r.pe < 1e-4  # answered by the Python path


def _same(a, b, what):
    assert a.success == b.success, what
    assert a.iterations == b.iterations and a.starts == b.starts, what
    if a.success:
        np.testing.assert_allclose(a.q, b.q, atol=1e-9, rtol=0, err_msg=what)
    else:
        assert a.reason == b.reason, what
    assert (math.isinf(a.error) and math.isinf(b.error)) or abs(a.error - b.error) < 1e-9, what


def test_reach_ik_answers_equal_the_python_loops(fetch, python_path):
    _built()
    rng = np.random.default_rng(11)
    targets = _targets(fetch, rng, 120)
    kinds = [dict(), dict(position_only=True), dict(starts=3, seed=5), dict(q0=fetch.neutral(), max_iter=40)]
    solved = 0
    for k, T in enumerate(targets):
        kw = kinds[k % len(kinds)]
        native = fetch.ik(T, **kw)
        with python_path():
            assert not kdls.native()
            python = fetch.ik(T, **kw)
        _same(native, python, f"target {k} {kw}")
        solved += native.success
    assert 20 <= solved <= 100  # both kinds of answer were compared


def test_augment_solver_answers_equal_the_python_loops(fetch, python_path):
    _built()
    rng = np.random.default_rng(12)
    sv = ik.solver(fetch, seed=3)
    targets = _targets(fetch, rng, 90)
    starts = [sv.random() for _ in range(len(targets))]
    reached = 0
    for k, (T, q0) in enumerate(zip(targets, starts)):
        mode = ("pose", "axis", "zaxis")[k % 3]
        goal = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
        a = sv.solve(goal, q0, mode, iters=300, tol=1e-5, rot_tol=1e-4)
        with python_path():
            b = sv.solve(goal, q0, mode, iters=300, tol=1e-5, rot_tol=1e-4)
        ok = a[1] < 1e-5 and a[2] < 1e-4
        assert ok == (b[1] < 1e-5 and b[2] < 1e-4), (k, mode)
        if ok:
            np.testing.assert_allclose(a[0], b[0], atol=1e-9, rtol=0, err_msg=f"target {k} {mode}")
        else:  # the closest configuration to a goal far out of reach: a stretched, near-singular arm, on which the
            # damped steps magnify rounding (measured: up to 4e-6 in a joint after 50 iterations; the error agrees)
            np.testing.assert_allclose(a[0], b[0], atol=1e-4, rtol=0, err_msg=f"target {k} {mode}")
            assert abs(a[1] - b[1]) < 1e-6 and abs(a[2] - b[2]) < 1e-4, (k, mode, a[1:], b[1:])
        reached += ok
    assert 10 <= reached <= 80


def test_free_ik_answers_equal_the_python_loops(fetch, python_path):
    """The Solver's collision-free IK (many solves, collision checks, rolls) in the channel scene, both paths."""
    _built()
    robot = RobotModel.fetch(torso=TORSO)
    robot.add_box("table", (1.2, 1.2, 0.75), np.array([[1, 0, 0, 1.0], [0, 1, 0, 0], [0, 0, 1, 0.375], [0, 0, 0, 1.0]]))
    rng = np.random.default_rng(13)
    for k, T in enumerate(_targets(robot, rng, 30)):
        answers = []
        for python in (False, True):
            sv = ik.solver(robot, seed=k)
            if python:
                with python_path():
                    answers.append(sv.free_ik(T, sv.seeds(None, 1, 3), (0.0, math.pi / 2), screen=True))
            else:
                answers.append(sv.free_ik(T, sv.seeds(None, 1, 3), (0.0, math.pi / 2), screen=True))
        (qa, ea, pa, ra), (qb, eb, pb, rb) = answers
        assert (qa is None) == (qb is None) and pa == pb and ra == rb, k
        assert abs(ea - eb) < 1e-9, k
        if qa is not None:
            np.testing.assert_allclose(qa, qb, atol=1e-9, rtol=0)


RULES = [dict(mode="pose", limits="angles", jacobian="frame", stall=True),  # RobotModel.ik's
         dict(mode="position", limits="angles", jacobian="frame", stall=False),
         dict(mode="axis", w_rot=3.0, limits="entries", stall=True),  # the Solver's
         dict(mode="zaxis", w_rot=3.0, limits="entries", stall=False),
         dict(mode="pose", w_rot=3.0, limits=None, stall=True)]


def _agree(a, b, what):
    assert a.converged == b.converged and a.iterations == b.iterations, what
    tol = 1e-9 if a.converged else 1e-4  # far out of reach: a stretched arm magnifies rounding (see above)
    np.testing.assert_allclose(a.q_best, b.q_best, atol=tol, rtol=0, err_msg=what)
    if a.converged:
        np.testing.assert_allclose(a.q, b.q, atol=1e-9, rtol=0, err_msg=what)
    assert abs(a.pe_best - b.pe_best) < 1e-6 and abs(a.ang - b.ang) < 1e-4, what


def test_both_paths_of_dls_follow_every_rule_the_same(fetch, python_path):
    """Every mode, limit rule, weight and stall setting: the compiled run and the Python run of `dls` itself."""
    _built()
    rng = np.random.default_rng(17)
    m, d, fid = fetch.model, fetch.model.createData(), fetch.ee_frame
    converged = 0
    for k, T in enumerate(_targets(fetch, rng, 100)):
        rules = RULES[k % len(RULES)]
        if rules["limits"] is None and k % 2:  # no limits, out of reach: the joints wind without bound (chaotic)
            continue
        q0 = fetch.random_configuration(rng)
        a = kdls.dls(m, d, fid, q0, T[:3, 3], T[:3, :3], iters=150, **rules)
        with python_path():
            b = kdls.dls(m, d, fid, q0, T[:3, 3], T[:3, :3], iters=150, **rules)
        _agree(a, b, f"target {k} {rules}")
        converged += a.converged
    assert 10 <= converged <= 80


def test_the_stall_exit_stops_a_run_that_stagnates_and_only_then(fetch, python_path):
    """A goal far out of reach: with `stall` the run ends at a multiple of STALL_WINDOW, well before its budget,
    the best error then within 2 % of where it was STALL_WINDOW iterations before; without, the budget is spent."""
    _built()
    m, d, fid = fetch.model, fetch.model.createData(), fetch.ee_frame
    far = fetch.base[:3, 3] + np.array([3.0, 0.0, 1.0])
    for python in (False, True):
        with python_path(python):
            on = kdls.dls(m, d, fid, fetch.neutral(), far, np.eye(3), iters=300, stall=True, limits="angles")
            off = kdls.dls(m, d, fid, fetch.neutral(), far, np.eye(3), iters=300, stall=False, limits="angles")
        assert not on.converged and not off.converged
        assert off.iterations == 300
        assert on.iterations < 300 and (on.iterations - 1) % kdls.STALL_WINDOW == 0, on.iterations
        assert off.pe_best <= on.pe_best < off.pe_best * 1.05


def test_the_memo_answers_a_run_asked_again_with_its_own_copies(fetch):
    m, d, fid = fetch.model, fetch.model.createData(), fetch.ee_frame
    T = fetch.fk(fetch.random_configuration(np.random.default_rng(5)))
    memo = kdls.Memo(limit=2)
    rules = dict(mode="axis", w_rot=3.0, stall=True, limits="entries")
    a = memo.dls(m, d, fid, fetch.neutral(), T[:3, 3], T[:3, :3], **rules)
    a.q_best[:] = 9.0  # the caller's copy: the memo's own is untouched
    b = memo.dls(m, d, fid, fetch.neutral(), T[:3, 3], T[:3, :3], **rules)
    ref = kdls.dls(m, d, fid, fetch.neutral(), T[:3, 3], T[:3, :3], **rules)
    assert memo.hits == 1
    np.testing.assert_array_equal(b.q_best, ref.q_best)
    assert (b.pe_best, b.iterations, b.converged) == (ref.pe_best, ref.iterations, ref.converged)
    memo.dls(m, d, fid, fetch.neutral(), T[:3, 3], T[:3, :3], **dict(rules, mode="pose"))  # other rules: a miss
    assert memo.hits == 1 and len(memo.answers) == 2
    memo.dls(m, d, fid, fetch.neutral(), T[:3, 3], T[:3, :3], **dict(rules, w_rot=1.0))  # beyond its limit
    assert len(memo.answers) == 1


def _cluttered(rng: np.random.Generator) -> RobotModel:
    robot = RobotModel.fetch(torso=TORSO)
    with robot.adding():
        robot.add_box("table", (1.2, 1.2, 0.75), np.array([[1, 0, 0, 1.0], [0, 1, 0, 0], [0, 0, 1, 0.375],
                                                            [0, 0, 0, 1.0]]))
        for k in range(12):
            T = np.eye(4)
            T[:3, :3] = pin.exp3(rng.normal(size=3))
            T[:3, 3] = rng.uniform([0.2, -0.8, 0.5], [1.1, 0.8, 1.5])
            robot.add_box(f"box{k}", tuple(rng.uniform(0.03, 0.25, 3)), T)
    return robot


def test_the_compiled_broadphase_answers_every_collision_query_as_all_pairs_do(python_path):
    """RobotModel.in_collision and the Solver's collides/colliding through broadphase.candidates (compiled at any
    number of pairs) against Pinocchio's check of every pair, and the candidates against PairScreen's."""
    _built()
    rng = np.random.default_rng(21)
    robot = _cluttered(rng)
    assert broadphase.available(robot.model, robot.ee_frame)
    sv = ik.solver(robot, exclude=("box3", "table"), seed=0)
    collide, n = 0, 300
    for k in range(n):
        q = robot.random_configuration(rng)
        every = bool(pin.computeCollisions(robot.model, robot.data, robot.geom, robot.gdata, q, True))
        assert robot.in_collision(q) == every, k
        collide += every
        near = broadphase.candidates(robot.pair_screen(), robot.model, robot.ee_frame, q, robot.gdata,
                                     robot.placement_version, robot.data)
        pin.updateGeometryPlacements(robot.model, robot.data, robot.geom, robot.gdata, q)
        assert near == robot.pair_screen().candidates(robot.gdata, robot.placement_version, robot.data), k
        native_hit, native_pairs = sv.collides(q), sv.colliding(q)
        with python_path():
            assert sv.collides(q) == native_hit and sv.colliding(q) == native_pairs, k
        if k == n // 2:  # an obstacle moved: the fixed boxes are recomputed
            gid = robot.obstacle_ids("box0")[0]
            T = np.eye(4)
            T[:3, 3] = (0.5, 0.0, 1.0)
            robot.set_obstacle_pose(gid, T)
    assert 0.2 * n < collide < 0.95 * n  # both answers were compared


def test_the_environment_variable_forces_the_python_path():
    import subprocess
    import sys

    code = "from affpddl.semattach.kinematics import dls; print(dls.native())"
    env = dict(os.environ)
    out = {}
    for value in ("1", "0", ""):
        env[kdls.NO_NATIVE_ENV] = value
        out[value] = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.strip()
    assert out == {"1": "False", "0": "True", "": "True"}



def _copied_check(robot: RobotModel, start: np.ndarray):
    """The motion check as a copy of the robot's geometry makes it (the reference for motions.Collisions): the
    robot's pairs, then each held piece with each link off the hand that is apart at `start`; q -> (collides,
    colliding pairs)."""
    from affpddl.semattach.motions import TOOL_ROBOT_MARGIN

    geom = robot.geom.copy()
    objs = geom.geometryObjects
    hand = robot.model.frames[robot.ee_frame].parentJoint
    base = len(geom.collisionPairs)
    for a in robot.attached_ids:
        for b in range(len(robot.robot_geometries)):
            if objs[b].parentJoint != hand:
                geom.addCollisionPair(pin.CollisionPair(a, b))
    gdata = pin.GeometryData(geom)
    for k in range(len(geom.collisionPairs)):
        gdata.collisionRequests[k].security_margin = robot.gdata.collisionRequests[k].security_margin \
            if k < base else TOOL_ROBOT_MARGIN
    data = robot.model.createData()
    pin.computeCollisions(robot.model, data, geom, gdata, start, False)
    keep = list(range(base)) + [k for k in range(base, len(geom.collisionPairs))
                                if not gdata.collisionResults[k].isCollision()]

    def check(q):
        pin.computeCollisions(robot.model, data, geom, gdata, q, False)
        hits = [k for k in keep if gdata.collisionResults[k].isCollision()]
        cps = geom.collisionPairs
        return bool(hits), [(objs[cps[k].first].name, objs[cps[k].second].name) for k in hits]
    return check


def test_the_motion_check_answers_as_a_copy_of_the_geometry_made_at_its_start_would():
    """motions.Collisions (no copy while the obstacles stay put; the held pieces' pairs in a small model) against
    the copy it stands for, at random configurations: the same answer and the same colliding pairs in the same
    order, before and after an obstacle moved (the check keeps the obstacles where they were when it was made)."""
    import coal

    from affpddl.semattach.kinematics import pose_matrix
    from affpddl.semattach.motions import Collisions

    rng = np.random.default_rng(5)
    robot = _cluttered(rng)
    robot.attach([(coal.Box(0.5, 0.02, 0.02), pose_matrix((-0.15, 0.0, 0.0)))], name="held")
    start = robot.neutral()
    check, reference = Collisions(robot, start), _copied_check(robot, start)
    hits, tool_hits, n = 0, 0, 200
    for k in range(n):
        q = robot.random_configuration(rng)
        if k == n // 2:  # the obstacles move after the check was made: it keeps them where they were
            gid = robot.obstacle_ids("box0")[0]
            T = np.eye(4)
            T[:3, 3] = (0.6, 0.1, 0.9)
            robot.set_obstacle_pose(gid, T)
        hit, pairs = reference(q)
        assert check(q) == hit and check.pairs(q) == pairs, k
        hits += hit
        tool_hits += any(a.startswith("held") and b in robot.robot_geometries for a, b in pairs)
    assert 0.2 * n < hits < 0.95 * n and tool_hits > 0  # both kinds of pair were met
    assert Collisions(robot, start)(q) == _copied_check(robot, start)(q)[0]  # made after the move: the new place
