"""Where a picture is taken from: a pinhole camera (PyBullet's view and projection matrices, and the projection of
3D points to pixels with them) and the framings used for pictures of a SimWorld: the whole scene, the task's
bodies, any set of bounding boxes.

Conventions: z up; pixel coordinates u right, v down from the image's top-left corner; `fov` the vertical field
of view in degrees; a bounding box is (lo, hi) corners in the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from affpddl.sim.physics import pb
from affpddl.sim.world import SimWorld


@dataclass(frozen=True)
class Camera:
    """A pinhole camera at `eye` looking at `target` (z up), `fov` the vertical field of view in degrees."""

    eye: tuple[float, float, float] = (2.45, 1.55, 1.75)
    target: tuple[float, float, float] = (0.75, 0.0, 0.70)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    width: int = 640
    height: int = 480
    fov: float = 40.0
    near: float = 0.05
    far: float = 20.0

    def view_matrix(self) -> list[float]:
        return list(pb.computeViewMatrix(list(self.eye), list(self.target), list(self.up)))

    def projection_matrix(self) -> list[float]:
        return list(pb.computeProjectionMatrixFOV(self.fov, self.width / self.height, self.near, self.far))

    def sized(self, width: int, height: int) -> "Camera":
        return replace(self, width=int(width), height=int(height))

    def project(self, points) -> np.ndarray:
        """Pixel coordinates (u right, v down; column 2 is the clip w, <= 0 behind the camera) of 3D points."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        V = np.array(self.view_matrix()).reshape(4, 4).T  # PyBullet matrices are column-major
        Pr = np.array(self.projection_matrix()).reshape(4, 4).T
        clip = (Pr @ V @ np.c_[P, np.ones(len(P))].T).T
        w = clip[:, 3]
        safe = np.where(np.abs(w) < 1e-12, 1e-12, w)
        u = (clip[:, 0] / safe + 1) / 2 * self.width
        v = (1 - clip[:, 1] / safe) / 2 * self.height
        return np.c_[u, v, w]


def bounding_boxes(sim: SimWorld, names) -> list[tuple[np.ndarray, np.ndarray]]:
    """The world bounding boxes of every link of the named bodies and obstacles."""
    named = {**sim.obstacles, **sim.bodies}
    return [tuple(np.asarray(v, dtype=float) for v in pb.getAABB(named[n], link, physicsClientId=sim.client))
            for n in names if n in named for link in sim.links_of(n)]


def default_camera(sim: SimWorld, width: int = 640, height: int = 480, *,
                   direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0) -> Camera:
    """A camera from the front-left above (the robot faces +x; its left is +y; elevation ≈ 42°) that frames the
    robot, the obstacles and the bodies: the corners of their bounding boxes, cut 0.1 m below the lowest body (a
    table's legs are not of interest), fit in the image."""
    c = sim.client
    boxes = bounding_boxes(sim, [*sim.obstacles, *sim.bodies])
    if sim.robot is not None:
        n = pb.getNumJoints(sim.robot, physicsClientId=c)
        boxes += [tuple(np.asarray(v) for v in pb.getAABB(sim.robot, j, physicsClientId=c)) for j in range(-1, n)]
    if not boxes:
        return Camera(width=width, height=height, fov=fov)
    floor = None
    if sim.bodies:
        floor = min(a[2] for a, _ in bounding_boxes(sim, sim.bodies)) - 0.1
    return fit_camera(boxes, width, height, direction=direction, fov=fov, floor=floor)


def task_camera(sim: SimWorld, focus: Sequence[str], width: int = 640, height: int = 480, *,
                direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0, reach: float = 0.15,
                regions: Sequence[tuple[np.ndarray, np.ndarray]] = ()) -> Camera:
    """A camera framed on the task: the bounding boxes of the `focus` bodies (the goal's objects, the tools)
    and of `regions` (lo, hi corners), with every obstacle whose box comes within `reach` of theirs (a
    barrier, a channel's walls) -- but not one larger than 0.8 m (a table: only its top under the task,
    which the framing includes down to 0.05 m below the lowest focus body).  The robot is not framed."""
    boxes = bounding_boxes(sim, focus) + [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in regions]
    if not boxes:
        return default_camera(sim, width, height, direction=direction, fov=fov)
    lo = np.min([b[0] for b in boxes], axis=0) - reach
    hi = np.max([b[1] for b in boxes], axis=0) + reach
    for name in sim.obstacles:
        for a, b in bounding_boxes(sim, [name]):
            if np.all(b >= lo) and np.all(a <= hi) and np.max(b - a) <= 0.8:
                boxes.append((a, b))
    floor = min(a[2] for a, _ in boxes) - 0.05
    return fit_camera(boxes, width, height, direction=direction, fov=fov, floor=floor)


def fit_camera(boxes: Sequence[tuple[np.ndarray, np.ndarray]], width: int, height: int, *,
               direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0, floor: float | None = None,
               margin: float = 0.05, up: Sequence[float] = (0.0, 0.0, 1.0)) -> Camera:
    """The camera looking along -`direction` at which the corners of `boxes` (cut at z = `floor`) fill the
    image within a `margin` (a fraction of its size) and are centred in it."""
    lo = np.min([np.asarray(a, float) for a, _ in boxes], axis=0)
    hi = np.max([np.asarray(b, float) for _, b in boxes], axis=0)
    if floor is not None:
        lo[2] = max(lo[2], floor)
    centre = (lo + hi) / 2
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    cam = Camera((0.0, 0.0, 0.0), tuple(float(v) for v in centre), tuple(float(v) for v in up), width=width,
                 height=height, fov=fov)
    corners = np.array([[x, y, max(z, lo[2])] for a, b in boxes for x in (a[0], b[0]) for y in (a[1], b[1])
                        for z in (a[2], b[2])])
    # The distance at which every corner of every bounding box is inside the image with the margin
    # (bisection), then the camera shifted sideways so that the corners' picture is centred; three rounds.
    target = centre.copy()
    for _ in range(3):
        near, far = 0.1, 50.0
        for _ in range(40):
            mid = (near + far) / 2
            test = replace(cam, eye=tuple(float(v) for v in target + d * mid), target=tuple(float(v) for v in target))
            uvw = test.project(corners)
            inside = np.all(uvw[:, 2] > 0) and np.all(
                (uvw[:, 0] >= margin * width) & (uvw[:, 0] <= (1 - margin) * width)
                & (uvw[:, 1] >= margin * height) & (uvw[:, 1] <= (1 - margin) * height))
            near, far = (near, mid) if inside else (mid, far)
        cam = replace(cam, eye=tuple(float(v) for v in target + d * far), target=tuple(float(v) for v in target))
        uvw = cam.project(corners)
        du = (uvw[:, 0].min() + uvw[:, 0].max()) / 2 - width / 2
        dv = (uvw[:, 1].min() + uvw[:, 1].max()) / 2 - height / 2
        forward = -d
        right = np.cross(forward, np.asarray(cam.up, dtype=float))
        right /= np.linalg.norm(right)
        upv = np.cross(right, forward)
        scale = 2 * far * math.tan(math.radians(fov) / 2) / height  # metres per pixel at the target
        target = target + right * du * scale - upv * dv * scale
    return cam
