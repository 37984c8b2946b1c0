"""PyBullet, imported silenced, the physics constants, and the pose conventions between PyBullet and affpddl.

Physics.  Gravity -9.81 m/s² along -z, a fixed time step of 1/240 s (`TIME_STEP`), and the same lateral friction
coefficient on every shape, `DEFAULT_FRICTION` = 0.5 (the value of notes/scenes.md; PyBullet's own default is also
0.5, but it is set explicitly here so the number is ours), no restitution, and rolling friction only on the
scene's bodies (`affpddl.sim.bodies.ROLLING_FRICTION`).

Poses.  affpddl writes a pose as a 4x4 homogeneous matrix, or a position and a unit quaternion (w x y z);
PyBullet takes a position and a quaternion (x y z w): `to_pb` and `from_pb` convert.  URDF origins are
roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll) (`rpy_matrix`, `matrix_rpy`).

Silencing: PyBullet prints its build time on import and C++ warnings on stdout that Python cannot intercept;
`quiet()` redirects fd 1 to /dev/null around the import, connect, loadURDF and the shape creation calls.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys

import numpy as np


@contextlib.contextmanager
def quiet(fds: tuple[int, ...] = (1,)):
    """Redirect the process's file descriptors `fds` (1: C printf) to /dev/null for the block."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # pragma: no cover
            pass
    saved = []
    try:
        for fd in fds:
            saved.append((fd, os.dup(fd)))
    except OSError:  # pragma: no cover - no such fd
        for _, s in saved:
            os.close(s)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd, _ in saved:
            os.dup2(devnull, fd)
        yield
    finally:
        _c_flush()  # what C buffered goes to /dev/null, not out after the restore
        for fd, s in saved:
            os.dup2(s, fd)
            os.close(s)
        os.close(devnull)


def _c_flush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # pragma: no cover - no libc
        pass


with quiet((1, 2)):  # the build time goes to stderr
    import pybullet as pb  # noqa: F401  (the one import of PyBullet: the other modules take `pb` from here)

TIME_STEP = 1.0 / 240.0
GRAVITY = -9.81
DEFAULT_FRICTION = 0.5  # lateral friction coefficient of every shape (notes/scenes.md)


# ----------------------------------------------------------------------------------------------- small geometry --
def pose_matrix(position=(0.0, 0.0, 0.0), orientation=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 from a position and a unit quaternion (w x y z)."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(orientation)
    T[:3, 3] = position
    return T


def quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = (float(c) for c in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w x y z) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return (w / n, x / n, y / n, z / n)


def xyzw(q_wxyz) -> list[float]:
    w, x, y, z = q_wxyz
    return [x, y, z, w]


def from_pb(pos, orn_xyzw) -> np.ndarray:
    x, y, z, w = orn_xyzw
    return pose_matrix(pos, (w, x, y, z))


def to_pb(T: np.ndarray) -> tuple[list[float], list[float]]:
    return [float(v) for v in T[:3, 3]], xyzw(matrix_to_quat(T[:3, :3]))


def inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    sp = -float(R[2, 0])
    if abs(sp) < 1 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])
    # gimbal lock: put it all in yaw
    return 0.0, math.copysign(math.pi / 2, sp), math.atan2(-R[0, 1], R[1, 1])


def axis_angle(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R."""
    c = max(-1.0, min(1.0, (np.trace(R) - 1) / 2))
    angle = math.acos(c)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # near pi: the axis from the symmetric part
        M = (R + np.eye(3)) / 2
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / math.sqrt(max(M[k, k], 1e-12))
        return axis * angle
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(angle))
    return w * angle


def exp3(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    return axis_angle(w / angle, angle)

