"""Collision-free joint-space paths for the arm: RRT-Connect with shortcutting.

`plan_path(robot, start, goal)` returns a list of configurations from start to
goal (Pinocchio q vectors of `robot`) whose straight joint-space segments are
collision-free in the robot's model (checked every `step` radians of the
largest joint motion), or None.  It tries the direct segment first.  Seeded:
the same query gives the same path.  (Kuffner & LaValle, "RRT-Connect: an
efficient approach to single-query path planning", ICRA 2000.)
"""

from __future__ import annotations

import numpy as np

from affpddl.semattach.robot import RobotModel


def _segment_free(robot: RobotModel, a: np.ndarray, b: np.ndarray, step: float) -> bool:
    n = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / step)))
    for k in range(1, n + 1):
        if robot.in_collision(robot.from_angles(a + (b - a) * (k / n))):
            return False
    return True


def plan_path(robot: RobotModel, start: np.ndarray, goal: np.ndarray, *, step: float = 0.05,
              extend: float = 0.4, iterations: int = 2500, seed: int = 0) -> list[np.ndarray] | None:
    a0, b0 = robot.to_angles(start), robot.to_angles(goal)
    lo, hi = robot.lower, robot.upper
    if robot.in_collision(robot.from_angles(b0)):
        return None
    if _segment_free(robot, a0, b0, step):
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
        if not _segment_free(robot, base, new, step):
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
                return [robot.from_angles(q) for q in _shortcut(robot, path, step, rng)]
    return None


def _shortcut(robot: RobotModel, path: list[np.ndarray], step: float, rng, rounds: int = 60) -> list[np.ndarray]:
    path = list(path)
    for _ in range(rounds):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        if _segment_free(robot, path[i], path[j], step):
            path = path[: i + 1] + path[j:]
    return path
