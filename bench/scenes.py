"""Generated scenes for the scaling benchmark: the push-screwdriver task with N extra candidate tools.

    python bench/scenes.py N [--seed S] [-o DIR]      # writes DIR/push-screwdriver-N.pddl, prints its path

`clutter(n, out_dir, seed)` writes problems/push-screwdriver.pddl's problem with `n` extra bodies lying on its
table: sticks (boxes, long and thin), blocks (boxes, squat) and L-hooks (two boxes: a shaft and a hook at one
end), of sizes drawn from ranges, at random positions and headings.  The extra bodies are named `obj-001` ...
(nothing in a name says what the body is or whether it would do), listed before the scene's own objects, and
are rigid bodies with a mass, like the scene's.

Where they may lie: on the table top (1 cm inside its edges), their footprints (the xy-rectangles of their
boxes) GAP (6 mm) from each other and CLEAR (3 cm) from the footprint of anything already in the scene (the
convex hull of each convex collision piece of each body and obstacle above the table, and of the region),
and out of a corridor in front of the barrier's slot (x 0.40 .. 0.76, |y| < 0.12), so that the task stays the
task: a body in the slot's approach would be a new obstacle, not a new candidate.  200 bodies of these sizes
do not fit on this table by random placement (random sequential placement jams near 100), so the table is
first packed densely (`slots`: bottom-left packing of a random pool on a 2.5 mm occupancy raster, headings
in quarter turns), then `n` of the packed bodies are chosen at random: a few lie all over the table, 200
make a crowded table, every one where the packing put it.  The written file is loaded and its world built
once as a check (no extra body overlaps another or rests on nothing).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DOMAIN = ROOT / "domains" / "tooluse.pddl"
BASE = ROOT / "problems" / "push-screwdriver.pddl"
TABLE_TOP = 0.75
EDGE = 0.01  # m inside the table's edges
GAP = 0.006  # m between extra bodies
CLEAR = 0.03  # m around what is already in the scene
CORRIDOR = (0.40, 0.76, -0.12, 0.12)  # x0, x1, y0, y1: the approach to the slot stays free
POOL = 260  # bodies drawn for the packing (217 of them fit, seed 0)


# ------------------------------------------------------------------------------------------------ footprints
def _rect(cx: float, cy: float, yaw: float, lx: float, ly: float) -> np.ndarray:
    """The 4 corners (4 x 2) of an lx x ly rectangle centred at (cx, cy), turned by yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-lx, -ly], [lx, -ly], [lx, ly], [-lx, ly]]) / 2
    return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons (k x 2, in order) overlap (the separating axis test)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])
        pa, pb = a @ normals.T, b @ normals.T
        if np.any((pa.min(axis=0) >= pb.max(axis=0)) | (pb.min(axis=0) >= pa.max(axis=0))):
            return False
    return True


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """The distance between two convex polygons (0 when they overlap): the least vertex-edge distance."""
    if _overlap(a, b):
        return 0.0
    best = math.inf
    for p, q in ((a, b), (b, a)):
        s0, s1 = q, np.roll(q, -1, axis=0)
        d = s1 - s0
        L = np.einsum("ij,ij->i", d, d)
        for v in p:
            t = np.clip(np.einsum("ij,ij->i", v - s0, d) / np.where(L > 0, L, 1.0), 0.0, 1.0)
            best = min(best, float(np.min(np.linalg.norm(s0 + t[:, None] * d - v, axis=1))))
    return best


def _distance_bound(a: np.ndarray, b: np.ndarray) -> float:
    """A lower bound of the distance: the gap between the bounding boxes."""
    gap = np.maximum(0.0, np.maximum(a.min(axis=0) - b.max(axis=0), b.min(axis=0) - a.max(axis=0)))
    return float(np.linalg.norm(gap))


def _hull2d(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull
    hull = ConvexHull(points[:, :2])
    return points[hull.vertices, :2]


def _scene_footprints():
    """Footprints (convex xy polygons) of the base scene's solids (each convex collision piece) and regions
    above the table; the table's xy bounds."""
    from affpddl.frontend import load
    from affpddl.semattach.world import World

    task = load(DOMAIN, BASE)
    world = World.from_scene(task.problem.scene, BASE.parent)
    table = None
    polys = []
    for name, solid in world.solids.items():
        V = np.asarray(world.placed_mesh(name).vertices)
        if V[:, 2].max() <= TABLE_TOP + 1e-6:  # the table itself (and anything under its top)
            if table is None or np.ptp(V[:, 0]) * np.ptp(V[:, 1]) > np.ptp(table[:, 0]) * np.ptp(table[:, 1]):
                table = V
            continue
        placed = world._placed(name, solid.pose)  # each convex piece's hull: a compound's parts apart
        for piece, mat in zip(world._pieces[name], placed.mats):
            W = piece.sweep_local @ mat[:3, :3].T + mat[:3, 3]
            poly = _hull2d(W) if len(W) >= 3 and np.ptp(W[:, 0]) * np.ptp(W[:, 1]) > 1e-12 else None
            if piece.inflate or poly is None:  # a sphere or capsule: its points' bounds, grown by the radius
                r = piece.inflate
                a, b = W[:, :2].min(axis=0) - r, W[:, :2].max(axis=0) + r
                poly = np.array([[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]])
            polys.append(poly)
    for reg in world.regions.values():
        polys.append(_hull2d(np.asarray(reg.mesh.vertices)))
    lo, hi = table[:, :2].min(axis=0), table[:, :2].max(axis=0)
    return polys, (lo, hi)


# ------------------------------------------------------------------------------------------------ bodies
KINDS = ("stick", "block", "lhook", "stick", "block")  # drawn in turn


def _draw(kind: str, rng: np.random.Generator):
    """(parts, footprint rectangles in the body frame) of one body: parts are (size xyz, offset xyz) boxes."""
    u = lambda a, b: float(rng.uniform(a, b))
    if kind == "stick":
        length, w, h = u(0.08, 0.24), u(0.010, 0.020), u(0.010, 0.020)
        parts = [((length, w, h), (0.0, 0.0, 0.0))]
    elif kind == "block":
        parts = [((u(0.02, 0.055), u(0.02, 0.055), u(0.015, 0.05)), (0.0, 0.0, 0.0))]
    else:  # an L: a shaft along x, a hook along y at its +x end, both of the same cross-section
        length, hook, t = u(0.10, 0.22), u(0.025, 0.045), u(0.010, 0.016)
        side = 1.0 if rng.random() < 0.5 else -1.0
        parts = [((length, t, t), (0.0, 0.0, 0.0)),
                 ((t, hook, t), (length / 2 - t / 2, side * (hook / 2 + t / 2), 0.0))]
    return parts


def _footprints(parts, x: float, y: float, yaw: float) -> list[np.ndarray]:
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for (lx, ly, _), (ox, oy, _) in parts:
        out.append(_rect(x + c * ox - s * oy, y + s * ox + c * oy, yaw, lx, ly))
    return out


def _fmt(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) > 5e-5 else "0"


def _entry(name: str, parts, x: float, y: float, yaw: float, mass: float) -> str:
    h = max(size[2] for size, _ in parts)
    z = TABLE_TOP + h / 2
    if len(parts) == 1:
        (lx, ly, lz), _ = parts[0]
        shape = f"(box {_fmt(lx)} {_fmt(ly)} {_fmt(lz)})"
    else:
        shape = "(compound " + " ".join(
            f"(part (box {_fmt(lx)} {_fmt(ly)} {_fmt(lz)}) :pose ({_fmt(ox)} {_fmt(oy)} {_fmt(oz - (h - lz) / 2)}))"
            for (lx, ly, lz), (ox, oy, oz) in parts) + ")"
    return (f"    (body {name} :shape {shape} :pose ({_fmt(x)} {_fmt(y)} {_fmt(z)} 0 0 {_fmt(yaw)}) "
            f":mass {mass:.2f} :properties ((rigidity true)))")


RES = 0.0025  # m: the occupancy raster's pixel
HEADINGS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


class _Raster:
    """The table top as pixels, taken or free; a body fits where none of the pixels its footprint (grown by
    GAP) touches is taken.  Every free offset of a footprint is found at once from the summed-area table."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo = lo
        self.shape = (math.floor((hi[1] - lo[1]) / RES), math.floor((hi[0] - lo[0]) / RES))
        self.taken = np.zeros(self.shape, dtype=bool)
        self._sat = None

    def _span(self, a: float, b: float, axis: int) -> tuple[int, int]:
        """Pixels [i0, i1) that the interval [a, b] (world, along x: axis 0) touches."""
        o = self.lo[axis]
        return math.floor((a - o) / RES), math.ceil((b - o) / RES)

    def take_rect(self, a: np.ndarray, b: np.ndarray) -> None:
        j0, j1 = self._span(a[0], b[0], 0)
        i0, i1 = self._span(a[1], b[1], 1)
        self.taken[max(i0, 0):max(i1, 0), max(j0, 0):max(j1, 0)] = True
        self._sat = None

    def take_polygon(self, poly: np.ndarray, grow: float) -> None:
        """Pixels within `grow` (plus one pixel) of a convex polygon (either orientation)."""
        from scipy import ndimage

        r = math.ceil(grow / RES) + 1
        j0, j1 = self._span(poly[:, 0].min(), poly[:, 0].max(), 0)
        i0, i1 = self._span(poly[:, 1].min(), poly[:, 1].max(), 1)
        i0, j0 = max(i0 - r, 0), max(j0 - r, 0)
        i1, j1 = min(i1 + r, self.shape[0]), min(j1 + r, self.shape[1])
        if i0 >= i1 or j0 >= j1:
            return
        ys = self.lo[1] + (np.arange(i0, i1) + 0.5) * RES
        xs = self.lo[0] + (np.arange(j0, j1) + 0.5) * RES
        X, Y = np.meshgrid(xs, ys)
        edges = np.roll(poly, -1, axis=0) - poly
        dx, dy = X - poly[:, 0, None, None], Y - poly[:, 1, None, None]
        cross = edges[:, 0, None, None] * dy - edges[:, 1, None, None] * dx
        inside = np.all(cross >= 0, axis=0) | np.all(cross <= 0, axis=0)
        if not inside.any():  # thinner than a pixel: the pixels its vertices are in
            for x, y in poly:
                ii, jj = int((y - self.lo[1]) / RES) - i0, int((x - self.lo[0]) / RES) - j0
                if 0 <= ii < inside.shape[0] and 0 <= jj < inside.shape[1]:
                    inside[ii, jj] = True
        disk = np.hypot(*np.mgrid[-r:r + 1, -r:r + 1]) <= r
        self.taken[i0:i1, j0:j1] |= ndimage.binary_dilation(inside, structure=disk)
        self._sat = None

    def fits(self, rects: list[tuple[np.ndarray, np.ndarray]]):
        """(ok[i, j], (ox, oy)): whether the rectangles (body frame, already grown), their union's lower corner
        put at pixel (i, j)'s corner, touch only free pixels; (ox, oy) is that lower corner in the body frame."""
        if self._sat is None:
            self._sat = np.pad(np.cumsum(np.cumsum(self.taken, axis=0), axis=1), ((1, 0), (1, 0)))
        S = self._sat
        o = np.min([a for a, _ in rects], axis=0)
        top = np.max([b for _, b in rects], axis=0)
        h = math.ceil((top[1] - o[1]) / RES) + 1
        w = math.ceil((top[0] - o[0]) / RES) + 1
        ny, nx = self.shape[0] - h + 1, self.shape[1] - w + 1
        if ny <= 0 or nx <= 0:
            return np.zeros((0, 0), dtype=bool), o
        ok = np.ones((ny, nx), dtype=bool)
        for a, b in rects:
            j0, j1 = math.floor((a[0] - o[0]) / RES), math.ceil((b[0] - o[0]) / RES) + 1
            i0, i1 = math.floor((a[1] - o[1]) / RES), math.ceil((b[1] - o[1]) / RES) + 1
            count = (S[i1:i1 + ny, j1:j1 + nx] - S[i0:i0 + ny, j1:j1 + nx]
                     - S[i1:i1 + ny, j0:j0 + nx] + S[i0:i0 + ny, j0:j0 + nx])
            ok &= count == 0
        return ok, o


def _rects(parts, yaw: float, grow: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The parts' footprints in the body frame turned by yaw (a multiple of pi/2): (low, high) corners."""
    out = []
    for corners in _footprints(parts, 0.0, 0.0, yaw):
        out.append((corners.min(axis=0) - grow, corners.max(axis=0) + grow))
    return out


_SLOTS: dict = {}


def slots(seed: int = 0, pool: int = 300):
    """Every extra body of a pool that fits on the table, packed bottom-left first: `pool` bodies drawn at
    random (kinds in the order of KINDS), the largest first, each at the free place with the least y, then
    the least x, over the four headings (multiples of pi/2) — so that L-hooks nest into each other and
    blocks fill gaps.  [(kind, parts, x, y, yaw)] in packing order."""
    if (seed, pool) in _SLOTS:
        return _SLOTS[(seed, pool)]
    rng = np.random.default_rng(seed)
    fixed, (lo, hi) = _scene_footprints()
    x0, x1, y0, y1 = CORRIDOR
    fixed = fixed + [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]
    lo, hi = lo + EDGE, hi - EDGE
    raster = _Raster(lo, hi)
    for poly in fixed:
        raster.take_polygon(poly, CLEAR - GAP)  # the body's own footprint is grown by GAP
    bodies = [(KINDS[k % len(KINDS)], _draw(KINDS[k % len(KINDS)], rng)) for k in range(pool)]
    area = lambda parts: sum(lx * ly for (lx, ly, _), _ in parts)
    bodies.sort(key=lambda b: -area(b[1]))
    out = []
    for kind, parts in bodies:
        best = None
        for yaw in HEADINGS:
            ok, o = raster.fits(_rects(parts, yaw, GAP))
            idx = np.flatnonzero(ok)
            if len(idx):
                i, j = divmod(int(idx[0]), ok.shape[1])
                if best is None or (i, j) < best[0]:
                    best = ((i, j), yaw, o)
        if best is None:
            continue
        (i, j), yaw, o = best
        x, y = lo[0] + j * RES - o[0], lo[1] + i * RES - o[1]
        feet = _footprints(parts, x, y, yaw)
        assert all(_distance(f, g) >= CLEAR - 1e-9 for f in feet for g in fixed
                   if _distance_bound(f, g) < CLEAR), (kind, x, y, yaw)
        for a, b in _rects(parts, yaw, 0.0):
            raster.take_rect(a + (x, y), b + (x, y))
        out.append((kind, parts, float(x), float(y), yaw))
    _SLOTS[(seed, pool)] = out
    return out


def layout(n: int, seed: int = 0):
    """[(name, kind, parts, x, y, yaw)] for n extra bodies: n of `slots` chosen at random (so that a few lie
    all over the table, not in its first row), named in a random order."""
    every = slots(seed, POOL)
    if len(every) < n:
        raise RuntimeError(f"only {len(every)} extra bodies fit on the table; {n} asked for")
    rng = np.random.default_rng(seed + 7)
    chosen = rng.choice(len(every), size=n, replace=False)
    return [(f"obj-{i + 1:03d}",) + every[j] for i, j in enumerate(chosen)]


def clutter(n: int, out_dir: str | Path | None = None, seed: int = 0, check: bool = True) -> Path:
    """Write the push-screwdriver problem with n extra bodies; return the file's path."""
    out_dir = Path(tempfile.mkdtemp(prefix="affpddl-scene-")) if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = BASE.read_text()
    bodies = layout(n, seed)
    rng = np.random.default_rng(seed + 1)
    names = " ".join(b[0] for b in bodies)
    text, count = re.subn(r"\(:objects fetch - robot\s+", lambda m: m.group(0) + (names + " " if n else ""), text)
    assert count == 1, "the base problem's :objects changed shape"
    text = re.sub(r"\(define \(problem push-screwdriver\)", f"(define (problem push-screwdriver-{n})", text)
    entries = "\n".join(_entry(name, parts, x, y, yaw, float(rng.uniform(0.05, 0.6)))
                        for name, _, parts, x, y, yaw in bodies)
    at = text.index("    (region beyond")
    added = f"    ; {n} extra bodies (bench/scenes.py, seed {seed})\n" + entries + "\n" if n else ""
    text = text[:at] + added + text[at:]
    path = out_dir / f"push-screwdriver-{n}.pddl"
    path.write_text(text)
    if check:
        _check(path, [b[0] for b in bodies])
    return path


def _check(path: Path, extra: list[str]) -> None:
    from affpddl.frontend import load
    from affpddl.semattach.world import World

    task = load(DOMAIN, path)
    world = World.from_scene(task.problem.scene, path.parent)
    bad = [(a, b) for a, b, _ in world.initial_overlaps() if a in extra or b in extra]
    if bad:
        raise RuntimeError(f"{path}: extra bodies overlap: {bad[:5]}")
    for name in extra:
        if world.support(name, world.solids[name].pose) is None:
            raise RuntimeError(f"{path}: {name} rests on nothing")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("n", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--out", help="folder (default: a new temporary folder)")
    args = ap.parse_args()
    print(clutter(args.n, args.out, args.seed))


if __name__ == "__main__":
    main()
