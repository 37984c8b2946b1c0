"""Labelled synthetic tools built from primitives, in random poses (fixed seeds).

Every tool is built in a canonical frame (shaft along +x from x = 0; the "head" end at +x), unioned into
one watertight mesh and moved by a random rigid transform. Labels are by construction: `end_pos` / `end_neg`
give (flat, sharp) of the +x / -x end in the canonical frame, None where the construction leaves it
ambiguous (slanted hooks, hammer heads with a yawed claw).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from affpddl.semattach.shapes.parts import union_primitives

FLAT, ROUND, SHARP = (True, False), (False, False), (False, True)


@dataclass(frozen=True, eq=False)
class Tool:
    name: str
    mesh: trimesh.Trimesh  # world frame
    transform: np.ndarray  # canonical -> world
    length: float
    has_hook: bool
    end_pos: tuple[bool, bool] | None
    end_neg: tuple[bool, bool] | None

    def world(self, p) -> np.ndarray:
        return (self.transform @ np.r_[p, 1.0])[:3]


def _T(R=None, t=(0, 0, 0)):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = t
    return T


def box(size, centre, yaw_deg=0.0):
    m = trimesh.creation.box(size)
    m.apply_transform(_T(Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix(), centre))
    return m


def _along(m, p0, p1):
    """Move a z-aligned primitive centred at 0 to span p0 -> p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    R = trimesh.geometry.align_vectors([0, 0, 1], d / np.linalg.norm(d))
    T = R.copy()
    T[:3, 3] = (p0 + p1) / 2
    m.apply_transform(T)
    return m


def cyl(r, p0, p1, sections=32):
    return _along(trimesh.creation.cylinder(r, np.linalg.norm(np.subtract(p1, p0)), sections=sections), p0, p1)


def capsule(r, p0, p1):
    h = np.linalg.norm(np.subtract(p1, p0)) - 2 * r
    m = trimesh.creation.capsule(h, r, count=[24, 24])  # spans z in [-h/2 - r, h/2 + r] about its centre
    m.apply_translation(-m.bounds.mean(axis=0))
    return _along(m, p0, p1)


def cone(r, p0, tip):
    m = trimesh.creation.cone(r, np.linalg.norm(np.subtract(tip, p0)), sections=48)  # base at z=0
    d = np.subtract(tip, p0) / np.linalg.norm(np.subtract(tip, p0))
    T = trimesh.geometry.align_vectors([0, 0, 1], d)
    T[:3, 3] = p0
    m.apply_transform(T)
    return m


def sphere(r, c, subdivisions=3):
    m = trimesh.creation.icosphere(subdivisions, r)
    m.apply_translation(c)
    return m


def stick_box(L, w, t):
    return [box((L, w, t), (L / 2, 0, 0))], FLAT, FLAT


def stick_cyl(L, r):
    return [cyl(r, (0, 0, 0), (L, 0, 0))], FLAT, FLAT


def rod_round(L, r):
    return [capsule(r, (0, 0, 0), (L, 0, 0))], ROUND, ROUND


def stick_sharp(L, r, tip_len):
    return [cyl(r, (0, 0, 0), (L - tip_len, 0, 0)), cone(r, (L - tip_len - 0.0005, 0, 0), (L, 0, 0))], SHARP, FLAT


def l_hook(L, w, hook_len, angle_deg):
    """Box shaft along x; a box hook at the +x end pointing `angle_deg` from the shaft direction."""
    shaft = box((L, w, w), (L / 2, 0, 0))
    if angle_deg == 90:
        hook = box((w, hook_len + w / 2, w), (L - w / 2, (hook_len + w / 2) / 2, 0))
        return [shaft, hook], FLAT, FLAT
    a = np.radians(angle_deg)
    dirn = np.array([np.cos(a), np.sin(a), 0.0])
    c = np.array([L - w / 2, 0, 0]) + dirn * (hook_len / 2)
    hook = box((hook_len + w, w, w), c, yaw_deg=angle_deg)
    return [shaft, hook], None, FLAT


def t_head(L, r, head_len, head_t, head_h):
    shaft = cyl(r, (0, 0, 0), (L - head_t / 2, 0, 0))
    head = box((head_t, head_len, head_h), (L - head_t / 2, 0, 0))
    return [shaft, head], FLAT, FLAT


def crook(L, r, R, sweep_deg=200, n=10):
    parts = [cyl(r, (0, 0, 0), (L, 0, 0))]
    centre = np.array([L, R, 0.0])
    phis = np.radians(np.linspace(-90, -90 + sweep_deg, n + 1))
    pts = [centre + R * np.array([np.cos(p), np.sin(p), 0]) for p in phis]
    for p0, p1 in zip(pts[:-1], pts[1:]):
        parts.append(cyl(r, p0, p1, sections=16))
    for p in pts:
        parts.append(sphere(r, p, subdivisions=1))
    return parts, ROUND, FLAT


def book(a, b, c):
    return [box((a, b, c), (a / 2, 0, 0))], FLAT, FLAT


def screwdriver(handle_r=0.016, handle_len=0.10, shaft_r=0.003, shaft_len=0.15, tip=0.008):
    x1 = handle_len
    x2 = handle_len + shaft_len
    parts = [cyl(handle_r, (0, 0, 0), (x1, 0, 0)), cyl(shaft_r, (x1 - 0.002, 0, 0), (x2 - tip, 0, 0)),
             cone(shaft_r, (x2 - tip - 0.0005, 0, 0), (x2, 0, 0))]
    return parts, SHARP, FLAT


def hammer(handle=0.30, head=0.14, claw_yaw=25.0):
    L = handle
    parts = [box((L, 0.032, 0.025), (L / 2, 0, 0)),
             box((0.03, 0.07, 0.025), (L + 0.010, 0.0, 0.0)),  # neck across the handle end
             cyl(0.015, (L + 0.010, 0.030, 0), (L + 0.010, 0.065, 0)),  # face
             box((0.022, 0.055, 0.012), (L + 0.010, -0.055, 0), yaw_deg=claw_yaw)]  # claw
    return parts, None, FLAT


def catalogue() -> list[tuple[str, tuple, bool]]:
    """(name, (builder, args), has_hook) — 44 tools."""
    c = []
    for i, (L, w, t) in enumerate([(0.30, 0.02, 0.02), (0.45, 0.03, 0.015), (0.60, 0.025, 0.025),
                                   (0.35, 0.04, 0.012)]):
        c.append((f"stick_box{i}", (stick_box, (L, w, t)), False))
    for i, (L, r) in enumerate([(0.30, 0.01), (0.40, 0.015), (0.55, 0.008), (0.50, 0.02)]):
        c.append((f"stick_cyl{i}", (stick_cyl, (L, r)), False))
    for i, (L, r) in enumerate([(0.30, 0.01), (0.40, 0.015), (0.50, 0.02), (0.35, 0.012)]):
        c.append((f"rod_round{i}", (rod_round, (L, r)), False))
    for i, (L, r, tl) in enumerate([(0.30, 0.01, 0.04), (0.40, 0.012, 0.05), (0.35, 0.008, 0.03),
                                    (0.45, 0.015, 0.06)]):
        c.append((f"stick_sharp{i}", (stick_sharp, (L, r, tl)), False))
    for i, (L, r) in enumerate([(0.30, 0.004), (0.40, 0.003)]):  # thin: faces narrower than 10 mm
        c.append((f"thin_rod{i}", (lambda L, r: ([cyl(r, (0, 0, 0), (L, 0, 0))], (False, False),
                                                 (False, False)), (L, r)), False))
    for i, (L, w, h) in enumerate([(0.35, 0.02, 0.08), (0.45, 0.025, 0.10), (0.50, 0.02, 0.06),
                                   (0.40, 0.03, 0.12)]):
        c.append((f"l_hook90_{i}", (l_hook, (L, w, h, 90)), True))
    for i, (L, w, h, a) in enumerate([(0.40, 0.02, 0.09, 60), (0.45, 0.025, 0.10, 65),
                                      (0.40, 0.02, 0.09, 120), (0.50, 0.025, 0.10, 115)]):
        c.append((f"l_hook{a}_{i}", (l_hook, (L, w, h, a)), True))
    for i, (L, w, h) in enumerate([(0.40, 0.02, 0.012), (0.35, 0.025, 0.015)]):  # too short to hook
        c.append((f"short_hook{i}", (l_hook, (L, w, h, 90)), False))
    c.append(("bent_end15", (l_hook, (0.40, 0.02, 0.12, 15)), False))  # a bend, not a hook
    for i, (L, r, hl, ht, hh) in enumerate([(0.40, 0.01, 0.15, 0.025, 0.02), (0.50, 0.012, 0.20, 0.02, 0.015),
                                            (0.35, 0.008, 0.12, 0.03, 0.02), (0.45, 0.015, 0.18, 0.025, 0.025)]):
        c.append((f"t_head{i}", (t_head, (L, r, hl, ht, hh)), True))
    for i, (L, r, R) in enumerate([(0.35, 0.014, 0.045), (0.30, 0.012, 0.04), (0.45, 0.014, 0.05)]):
        c.append((f"crook{i}", (crook, (L, r, R)), True))
    for i, dims in enumerate([(0.235, 0.156, 0.030), (0.21, 0.148, 0.02)]):
        c.append((f"book{i}", (book, dims), False))
    for i, kw in enumerate([{}, dict(handle_r=0.014, shaft_r=0.0025, shaft_len=0.12),
                            dict(handle_r=0.018, handle_len=0.11, shaft_r=0.004, shaft_len=0.18, tip=0.012)]):
        c.append((f"screwdriver{i}", (lambda kw=kw: screwdriver(**kw), ()), False))
    for i, (L, yaw) in enumerate([(0.30, 25.0), (0.28, 20.0), (0.33, 30.0)]):
        c.append((f"hammer{i}", (hammer, (L, 0.14, yaw)), True))
    return c


def build(name: str, spec, has_hook: bool, seed: int) -> Tool:
    fn, args = spec
    prims, end_pos, end_neg = fn(*args)
    mesh = union_primitives(prims)
    L = float(mesh.bounds[1][0] - mesh.bounds[0][0])
    rng = np.random.default_rng(seed)
    T = _T(Rotation.random(random_state=seed).as_matrix(), rng.uniform(-0.5, 0.5, 3))
    mesh.apply_transform(T)
    return Tool(name, mesh, T, L, has_hook, end_pos, end_neg)


def tools() -> list[Tool]:
    return [build(n, spec, h, 1000 + i) for i, (n, spec, h) in enumerate(catalogue())]
