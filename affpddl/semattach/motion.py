"""Collision-free joint-space paths for the arm: RRT-Connect with shortcutting.

`plan_path(robot, start, goal)` returns a list of configurations from start to
goal (Pinocchio q vectors of `robot`) whose straight joint-space segments are
collision-free in the robot's model, or None.  A segment is checked at points
no point of the moving geometry (the links and a held tool) travels more than
`resolution` metres between (a bound from each joint's lever arm: the chain
beyond it plus the farthest attached geometry), and no joint more than `step`
radians: a long tool swings far for a small joint motion, and a check per
0.05 rad would let its end pass through a can.  A held tool is also checked
against the robot's own links (the model's reach checks leave that pair out;
a pan swung into the torso would stop the real arm).  It tries the direct
segment first.  Seeded: the same query gives the same path.  (Kuffner & LaValle, "RRT-Connect: an
efficient approach to single-query path planning", ICRA 2000.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from affpddl.semattach.kinematics import RobotModel

TOOL_ROBOT_MARGIN = 0.004  # m kept between a held tool and the robot's own links (not the hand holding it)


class Collisions:
    """`robot.in_collision` on a copy of its geometry with, in addition, every pair of a held (attached) piece
    and a robot geometry that is not on the end effector's joint (the hand) and apart at `start`."""

    def __init__(self, robot: RobotModel, start: np.ndarray) -> None:
        self.robot = robot
        attached = list(getattr(robot, "_attached", ()))
        self.geom = None
        if not attached:
            return
        geom = robot.geom.copy()
        objs = geom.geometryObjects
        hand = robot.model.frames[robot.ee_frame].parentJoint
        extra = [(a, b) for a in attached for b in range(len(robot.robot_geometries)) if objs[b].parentJoint != hand]
        base = len(geom.collisionPairs)
        for a, b in extra:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        gdata = pin.GeometryData(geom)
        for k in range(len(geom.collisionPairs)):
            gdata.collisionRequests[k].security_margin = robot.gdata.collisionRequests[k].security_margin \
                if k < base else TOOL_ROBOT_MARGIN
        data = robot.model.createData()
        pin.computeCollisions(robot.model, data, geom, gdata, start, False)
        apart = [k for k in range(base, len(geom.collisionPairs)) if not gdata.collisionResults[k].isCollision()]
        if len(apart) < len(extra):  # touching at the start (by design, or since the grasp): not a pair to check
            pairs = list(geom.collisionPairs)
            geom.removeAllCollisionPairs()
            for k in list(range(base)) + apart:
                geom.addCollisionPair(pairs[k])
            gdata = pin.GeometryData(geom)
            for k in range(len(geom.collisionPairs)):
                gdata.collisionRequests[k].security_margin = robot.gdata.collisionRequests[k].security_margin \
                    if k < base else TOOL_ROBOT_MARGIN
        self.geom, self.gdata, self.data = geom, gdata, data

    def __call__(self, q: np.ndarray) -> bool:
        if self.geom is None:
            return self.robot.in_collision(q)
        return bool(pin.computeCollisions(self.robot.model, self.data, self.geom, self.gdata, q, True))


def lever_arms(robot: RobotModel) -> np.ndarray:
    """For each arm joint, a bound on the distance from its axis of any point of the geometry it moves (the
    links after it and whatever is attached to the end effector), whatever the configuration: the lengths of
    the chain between them plus the geometry's offset and bounding radius (metres per radian)."""
    model, geom = robot.model, robot.geom
    link = [0.0] + [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(1, model.njoints)]
    out = np.zeros(model.njoints - 1)
    for g in geom.geometryObjects:
        p = g.parentJoint
        if p == 0:
            continue
        shape = g.geometry
        shape.computeLocalAABB()
        centre = g.placement.rotation @ np.asarray(shape.aabb_center) + g.placement.translation
        reach = float(np.linalg.norm(centre)) + float(shape.aabb_radius)
        for j in range(1, p + 1):  # a chain: joint j moves geometry on every joint p >= j
            out[j - 1] = max(out[j - 1], sum(link[j + 1:p + 1]) + reach)
    return out


def _segment_free(robot: RobotModel, a: np.ndarray, b: np.ndarray, step: float,
                  resolution: float | None = None, levers: np.ndarray | None = None, collides=None) -> bool:
    collides = robot.in_collision if collides is None else collides
    d = np.abs(b - a)
    n = float(np.max(d)) / step
    if resolution is not None and levers is not None:
        n = max(n, float(levers @ d) / resolution)
    n = max(1, int(np.ceil(n)))
    for k in _bisection(n):  # the end, then midpoints: a blocked segment is found after few checks
        if collides(robot.from_angles(a + (b - a) * (k / n))):
            return False
    return True


def _bisection(n: int) -> list[int]:
    """1..n in the order n, n/2, n/4, 3n/4, ... (every point once)."""
    out, queue, head = [n], [(0, n)], 0
    while head < len(queue):
        a, b = queue[head]
        head += 1
        if b - a >= 2:
            m = (a + b) // 2
            out.append(m)
            queue += [(a, m), (m, b)]
    return out


def plan_path(robot: RobotModel, start: np.ndarray, goal: np.ndarray, *, step: float = 0.05,
              resolution: float = 0.02, extend: float = 0.4, iterations: int = 2500,
              seed: int = 0) -> list[np.ndarray] | None:
    a0, b0 = robot.to_angles(start), robot.to_angles(goal)
    levers = lever_arms(robot)
    collides = Collisions(robot, start)

    def free(a, b) -> bool:
        return _segment_free(robot, a, b, step, resolution, levers, collides)

    lo, hi = robot.lower, robot.upper
    if collides(robot.from_angles(b0)):
        return None
    if free(a0, b0):
        return [robot.from_angles(a0), robot.from_angles(b0)]
    rng = np.random.default_rng(seed)
    trees = [([a0], [-1]), ([b0], [-1])]

    def nearest(tree, x):
        nodes = np.asarray(tree[0])
        return int(np.argmin(np.max(np.abs(nodes - x), axis=1)))

    def grow(tree, x) -> tuple[int, bool]:
        """Extend the tree toward x by at most `extend`; (index of the new node or -1, reached x)."""
        i = nearest(tree, x)
        base = tree[0][i]
        d = x - base
        dist = float(np.max(np.abs(d)))
        reached = dist <= extend
        new = x if reached else base + d * (extend / dist)
        if not free(base, new):
            return -1, False
        tree[0].append(new)
        tree[1].append(i)
        return len(tree[0]) - 1, reached

    def path_to(tree, i):
        out = []
        while i != -1:
            out.append(tree[0][i])
            i = tree[1][i]
        return out

    for it in range(iterations):
        x = rng.uniform(lo, hi)
        t_a, t_b = trees[it % 2], trees[(it + 1) % 2]
        i, _ = grow(t_a, x)
        if i < 0:
            continue
        target = t_a[0][i]
        while True:  # connect the other tree to the new node
            j, reached = grow(t_b, target)
            if j < 0:
                break
            if reached:
                pa, pb = path_to(t_a, i), path_to(t_b, j)
                path = (pa[::-1] + pb) if it % 2 == 0 else (pb[::-1] + pa)
                return [robot.from_angles(q) for q in _shortcut(free, path, rng)]
    return None


def _shortcut(free, path: list[np.ndarray], rng, rounds: int = 60) -> list[np.ndarray]:
    path = list(path)
    for _ in range(rounds):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        if free(path[i], path[j]):
            path = path[: i + 1] + path[j:]
    return path
