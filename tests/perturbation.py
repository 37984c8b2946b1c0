"""Small perturbations of a scene's start, for physics tests that must hold on any machine.

A physics outcome that a test asserts (the can did not move, the arm was blocked, the tool passed the slot)
must not hang on one floating-point path: another CPU, BLAS kernel or library build changes the details of a
contact (which edge a jammed tool rests on, how far an arm got). A test checks its outcome on the scene as
written (seed 0) and on a few perturbed starts (seeds 1, 2, ...): every movable body moved by up to
`SHIFT` (1 mm) along x and y and turned by up to `TURN` (1°) about the vertical through its frame's origin,
drawn uniformly from `numpy.random.default_rng(seed)` in the order the scene declares its bodies. Heights are
kept (a body resting on a support stays resting on it). The perturbed scene is what both the planner and the
simulator see.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from affpddl.frontend import Task

SHIFT = 1e-3  # m
TURN = math.radians(1.0)
SEEDS = (0, 1, 2)  # 0: the scene as written


def _turned(q: tuple[float, float, float, float], angle: float) -> tuple[float, float, float, float]:
    """The quaternion (w x y z) `q` preceded by a turn of `angle` about the world's z axis."""
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    w, x, y, z = q
    return (c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w)


def jitter(seed: int, k: int = 1) -> list[tuple[float, float, float]]:
    """`k` perturbations (dx, dy, dyaw) drawn as `perturbed` draws them; seed 0: none."""
    if seed == 0:
        return [(0.0, 0.0, 0.0)] * k
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-SHIFT, SHIFT), rng.uniform(-SHIFT, SHIFT), rng.uniform(-TURN, TURN)) for _ in range(k)]


def perturbed(task: Task, seed: int, bodies: tuple[str, ...] | None = None) -> Task:
    """`task` with its scene's movable bodies (or only `bodies`) moved as the module says; seed 0: unchanged."""
    if seed == 0:
        return task
    rng = np.random.default_rng(seed)
    scene = task.problem.scene
    moved = {}
    for name, body in scene.bodies.items():
        dx, dy, turn = rng.uniform(-SHIFT, SHIFT), rng.uniform(-SHIFT, SHIFT), rng.uniform(-TURN, TURN)
        if bodies is not None and name not in bodies:
            moved[name] = body
            continue
        x, y, z = body.pose.position
        pose = dataclasses.replace(body.pose, position=(x + dx, y + dy, z),
                                   orientation=_turned(body.pose.orientation, turn))
        moved[name] = dataclasses.replace(body, pose=pose)
    problem = dataclasses.replace(task.problem, scene=dataclasses.replace(scene, bodies=moved))
    return dataclasses.replace(task, problem=problem)
