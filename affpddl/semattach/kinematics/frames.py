"""Small rigid transforms, as 4x4 numpy arrays (metres, radians), and their Pinocchio and coal forms.

    tx(x)  rx(a)  rz(a)      a translation along x; rotations about x and z
    se3(T)                   pinocchio.SE3 of a 4x4
    coal_tf(T)               coal's transform of a 4x4
    cross3(a, b)             the cross product of two 3-vectors (np.cross costs ~20 µs on them)
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .collisions import coal


def cross3(a, b) -> np.ndarray:  # np.cross costs ~20 µs on 3-vectors
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def tx(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


def rx(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rz(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def coal_tf(T: np.ndarray):
    try:
        return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
    except AttributeError:  # pragma: no cover
        return coal.Transform3f(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
