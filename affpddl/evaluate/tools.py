"""Tool families of an evaluation grid: the shapes each family's parameters make.

A tool is built in its own frame lying flat: its parts' mid-plane at z = 0, its grip end at x = 0, the
rest of it toward +x (a mesh keeps its file's frame).  Every family is a product of parameter values
(affpddl.evaluate.grid) and each member a `Tool`: its parts (boxes and cylinders in the scene language's
conventions: a cylinder's length along its local z, poses as fixed-axis roll, pitch, yaw) or a mesh file,
its bounds, and a hash of its geometry.  Nothing here says what a tool is for: the planner sees shapes.

| kind | parameters (metres, degrees) | shape |
| --- | --- | --- |
| stick | length, width, thickness (0.02) | one box |
| dowel | diameter, length (0.5) | one cylinder along x |
| l-hook | shaft, arm, angle (90), width (0.02), thickness (0.02) | a shaft and, at its far end, an arm at `angle` from the shaft's forward direction (90: square; < 90 raked forward; > 90 swept back toward the grip) |
| t-bar | shaft, cross, width (0.02), thickness (0.02) | a shaft and a bar `cross` long across its far end |
| rake | shaft, head, tines (3), tine (0.05), width (0.02), thickness (0.02) | a shaft, a head bar `head` long across its far end, `tines` tines `tine` long pointing back along the shaft |
| spatula | handle (0.30), blade_width, blade_length (0.10), bend (0) | a handle and a thin blade bent up by `bend` |
| thesis | member: screwdriver, book, skillet, umbrella, hammer | the thesis's objects (problems/README.md) |
| mesh | glob, scale (1) | each file matched, as it is |
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

KINDS = ("stick", "dowel", "l-hook", "t-bar", "rake", "spatula", "thesis", "mesh")
PARAMS: dict[str, dict[str, float | None]] = {  # kind -> parameter -> default (None: required)
    "stick": {"length": None, "width": None, "thickness": 0.02},
    "dowel": {"diameter": None, "length": 0.5},
    "l-hook": {"shaft": None, "arm": None, "angle": 90.0, "width": 0.02, "thickness": 0.02},
    "t-bar": {"shaft": None, "cross": None, "width": 0.02, "thickness": 0.02},
    "rake": {"shaft": None, "head": None, "tines": 3, "tine": 0.05, "width": 0.02, "thickness": 0.02},
    "spatula": {"handle": 0.30, "blade_width": None, "blade_length": 0.10, "bend": 0.0},
    "thesis": {"member": None},
    "mesh": {"glob": None, "scale": 1.0},
}
LIMITS = {"angle": (30.0, 150.0), "bend": (0.0, 60.0), "tines": (1, 8)}  # the only bounded parameters
MAX_PARTS = 16  # PyBullet keeps at most 16 children of a compound collision shape


@dataclass(frozen=True)
class Part:
    kind: str  # "box" (full extents) or "cylinder" (radius, length along local z)
    dims: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def text(self) -> str:
        shape = f"({self.kind} {' '.join(_num(v) for v in self.dims)})"
        pose = " ".join(_num(v) for v in (*self.xyz, *self.rpy)) if any(self.rpy) else \
            " ".join(_num(v) for v in self.xyz)
        return f"(part {shape} :pose ({pose}))"

    def points(self) -> np.ndarray:
        """Points whose convex hull is the part (a cylinder's rims sampled every 5°), in the tool frame."""
        if self.kind == "box":
            h = np.asarray(self.dims) / 2.0
            local = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        else:
            r, length = self.dims
            a = np.radians(np.arange(0.0, 360.0, 5.0))
            rim = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
            local = np.concatenate([np.column_stack([rim, np.full(len(a), z)]) for z in (-length / 2, length / 2)])
        return local @ rpy_matrix(*self.rpy).T + np.asarray(self.xyz)


@dataclass(frozen=True)
class Tool:
    family: str
    index: int  # within its family
    params: tuple[tuple[str, object], ...]  # the family parameters that made it (name, value)
    parts: tuple[Part, ...] = ()
    mesh: str = ""  # a mesh file (absolute), instead of parts
    scale: float = 1.0
    mass: float = 0.3
    lo: tuple[float, float, float] = (0.0, 0.0, 0.0)  # bounds in the tool frame
    hi: tuple[float, float, float] = (0.0, 0.0, 0.0)
    digest: str = ""  # sha256 of the geometry (the parts' text, or the mesh file's bytes and scale)
    base_yaw: float = 0.0  # how the member lies by default (the thesis objects as in their problems)

    @property
    def label(self) -> str:
        return f"{self.family}-{self.index}"

    def shape_text(self, mesh_ref: str | None = None) -> str:
        if self.mesh:
            return f'(mesh "{mesh_ref or self.mesh}" :scale {_num(self.scale)})'
        return "(compound " + "\n                           ".join(p.text() for p in self.parts) + ")"


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """Fixed-axis roll about x, then pitch about y, then yaw about z (the scene language's convention)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _num(v: float) -> str:
    text = f"{float(v):.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _bar(length: float, width: float, thickness: float, start: np.ndarray, angle_deg: float) -> Part:
    """A box `length` long from `start` in the xy-plane at `angle_deg` from +x."""
    a = math.radians(angle_deg)
    centre = np.asarray(start, float) + 0.5 * length * np.array([math.cos(a), math.sin(a), 0.0])
    return Part("box", (length, width, thickness), tuple(float(c) for c in centre), (0.0, 0.0, a))


THESIS: dict[str, tuple[tuple[Part, ...], float, float]] = {  # member -> (parts, mass, base yaw): problems/
    "screwdriver": ((Part("cylinder", (0.016, 0.100), (0.0, 0.0, 0.0), (0.0, 1.5708, 0.0)),
                     Part("cylinder", (0.003, 0.150), (0.125, 0.0, 0.0), (0.0, 1.5708, 0.0))), 0.1, math.pi),
    "book": ((Part("box", (0.235, 0.156, 0.030), (0.0, 0.0, 0.0)),), 0.5, 0.0),
    "skillet": ((Part("cylinder", (0.130, 0.045), (0.0, 0.0, 0.0)),
                 Part("box", (0.175, 0.030, 0.020), (0.2175, 0.0, 0.0125))), 1.2, math.pi),
    "umbrella": ((Part("cylinder", (0.005, 0.080), (0.040, 0, 0), (0, 1.5708, 0)),
                  Part("cylinder", (0.030, 0.520), (0.340, 0, 0), (0, 1.5708, 0)),
                  Part("cylinder", (0.007, 0.120), (0.660, 0, 0), (0, 1.5708, 0)),
                  Part("cylinder", (0.014, 0.100), (0.770, 0, 0), (0, 1.5708, 0)),
                  Part("cylinder", (0.014, 0.050), (0.838, 0.012, 0), (0, 1.5708, 0.785)),
                  Part("cylinder", (0.014, 0.050), (0.858, 0.058, 0), (0, 1.5708, 1.5708)),
                  Part("cylinder", (0.014, 0.050), (0.838, 0.103, 0), (0, 1.5708, 2.356)),
                  Part("cylinder", (0.014, 0.040), (0.800, 0.118, 0), (0, 1.5708, 3.1416))), 0.4, math.pi),
    "hammer": ((Part("box", (0.300, 0.032, 0.025), (0.150, 0, 0)),
                Part("box", (0.030, 0.070, 0.025), (0.315, 0, 0)),
                Part("cylinder", (0.015, 0.030), (0.315, 0.050, 0), (1.5708, 0, 0)),
                Part("box", (0.022, 0.055, 0.012), (0.300, -0.060, 0), (0, 0, -0.436))), 0.6, 0.0),
}


def parts_of(kind: str, p: dict) -> tuple[Part, ...]:
    """The parts of a member of a primitive family, from its parameters (see the module's table)."""
    if kind == "stick":
        return (Part("box", (p["length"], p["width"], p["thickness"]), (p["length"] / 2, 0.0, 0.0)),)
    if kind == "dowel":
        return (Part("cylinder", (p["diameter"] / 2, p["length"]), (p["length"] / 2, 0.0, 0.0), (0.0, 1.5708, 0.0)),)
    w, t = p.get("width", 0.02), p.get("thickness", 0.02)
    if kind in ("l-hook", "t-bar", "rake"):
        shaft = Part("box", (p["shaft"], w, t), (p["shaft"] / 2, 0.0, 0.0))
        end = np.array([p["shaft"], 0.0, 0.0])
        if kind == "l-hook":  # the arm starts half a width back inside the shaft, so the corner is closed
            a = math.radians(p["angle"])
            start = end - 0.5 * w * np.array([math.cos(a), math.sin(a), 0.0])
            return shaft, _bar(p["arm"] + 0.5 * w, w, t, start, p["angle"])
        head = Part("box", (w, p["cross" if kind == "t-bar" else "head"], t), (p["shaft"] + w / 2, 0.0, 0.0))
        if kind == "t-bar":
            return shaft, head
        n = int(p["tines"])
        ys = [0.0] if n == 1 else list(np.linspace(-(p["head"] - w) / 2, (p["head"] - w) / 2, n))
        # tines pointing back from the head; one on the shaft's line would lie inside the shaft: left out
        tines = tuple(Part("box", (p["tine"], w, t), (p["shaft"] - p["tine"] / 2, float(y), 0.0)) for y in ys
                      if abs(y) >= w)
        return (shaft, head) + tines
    if kind == "spatula":
        handle = Part("box", (p["handle"], 0.025, 0.015), (p["handle"] / 2, 0.0, 0.0))
        b = math.radians(p["bend"])
        L = p["blade_length"]
        centre = (p["handle"] + 0.5 * L * math.cos(b), 0.0, 0.5 * L * math.sin(b))
        return handle, Part("box", (L, p["blade_width"], 0.004), centre, (0.0, -b, 0.0))
    raise ValueError(f"no parts for a {kind} family")


def make_tool(family: str, kind: str, index: int, params: dict, *, mesh_bounds=None, mesh_digest: str = "") -> Tool:
    """One member of a family.  `mesh_bounds` (lo, hi) and `mesh_digest` come with a mesh member."""
    items = tuple(sorted(params.items()))
    if kind == "mesh":
        lo, hi = mesh_bounds
        return Tool(family, index, items, mesh=str(params["file"]), scale=float(params.get("scale", 1.0)),
                    lo=tuple(map(float, lo)), hi=tuple(map(float, hi)), digest=mesh_digest)
    mass, yaw = 0.3, 0.0
    if kind == "thesis":
        parts, mass, yaw = THESIS[str(params["member"])]
    else:
        parts = parts_of(kind, params)
    pts = np.concatenate([q.points() for q in parts])
    text = " ".join(q.text() for q in parts)
    return Tool(family, index, items, parts=tuple(parts), mass=mass, lo=tuple(map(float, pts.min(axis=0))),
                hi=tuple(map(float, pts.max(axis=0))), digest=hashlib.sha256(text.encode()).hexdigest(),
                base_yaw=yaw)


def footprint(tool: Tool, yaw: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The tool turned by `yaw` about z: (xy min, xy max, lowest z) in the tool frame's origin."""
    R = rpy_matrix(0.0, 0.0, yaw)
    if tool.parts:
        pts = np.concatenate([q.points() for q in tool.parts])
    else:
        lo, hi = np.asarray(tool.lo), np.asarray(tool.hi)
        pts = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    pts = pts @ R.T
    return pts[:, :2].min(axis=0), pts[:, :2].max(axis=0), float(pts[:, 2].min())
