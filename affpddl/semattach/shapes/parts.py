"""A tool's surface mesh → convex parts (CoACD) → one superquadric per part.

The analysis sees one watertight surface: a compound body is first unioned (`union_primitives`, manifold3d
booleans) so nothing downstream can read how its parts were listed. Decompositions are cached in memory,
keyed by a hash of the mesh's vertices and faces and the decomposition settings.

They are also kept on disk, in the analysis cache (affpddl.cache: the user's cache folder, `--no-cache` or
AFFPDDL_CACHE_DIR=off to turn it off): one `.npz` entry per analysis, named by the same key and tagged with a
digest of the analysis code and the CoACD, NumPy, trimesh and SciPy versions, so that a changed analysis never
reads an old entry; the unions of compound bodies and the oriented-box extents likewise. What is stored is the
result exactly (float64 arrays, the fits' numbers), so a run that reads it answers as one that computes it.
With the disk cache off nothing is read or written outside the files the planner is given (tests/test_safety.py).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import trimesh

from .superquadric import Superquadric, fit_superquadric

__all__ = ["Part", "PartAnalysis", "union_primitives", "mesh_key", "analyse_parts", "clear_cache", "cache_info",
           "oriented_extents"]

DEFAULT_THRESHOLD = 0.05  # notes: 0.05 separates a screwdriver's handle and shaft; an L splits into its 2 parts
DEFAULT_POINTS = 600
# CoACD's search effort: 40 iterations x 10 nodes is ~2.5x faster than its defaults (150 x 20) and gave the
# same predicate verdicts on the 44 labelled fixtures (tests/test_shapes.py)
MCTS_ITERATIONS = 40
MCTS_NODES = 10  # surface points per part for the superquadric fit


@dataclass(frozen=True, eq=False)
class Part:
    """One convex part: its hull (vertices, faces), surface samples and superquadric."""

    vertices: np.ndarray
    faces: np.ndarray
    points: np.ndarray
    superquadric: Superquadric

    @property
    def centre(self) -> np.ndarray:
        return self.superquadric.t

    def extent_along(self, d: np.ndarray) -> tuple[float, float]:
        p = self.vertices @ d
        return float(p.min()), float(p.max())

    def mesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, process=False)


@dataclass(frozen=True, eq=False)
class PartAnalysis:
    key: str
    mesh: trimesh.Trimesh
    parts: tuple[Part, ...]
    seconds: float = 0.0  # time of the (uncached) decomposition + fits
    settings: dict = field(default_factory=dict)


def union_primitives(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One watertight mesh from overlapping primitives (manifold3d union); kept in the disk cache by the
    primitives' geometry (in their order), as the union computes it."""
    if len(meshes) == 1:
        out = meshes[0].copy()
    else:
        from affpddl import cache

        key = hashlib.sha1("".join(mesh_key(m) for m in meshes).encode()).hexdigest()
        tag = _code_tag()
        z = cache.load("union", key, tag)
        out = None
        if z is not None and {"vertices", "faces"} <= z.keys():
            v, f = z["vertices"], z["faces"]
            if v.ndim == 2 and v.shape[1] == 3 and f.ndim == 2 and f.shape[1] == 3 and f.size and \
                    f.dtype.kind in "iu" and 0 <= f.min() and f.max() < len(v):
                out = trimesh.Trimesh(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64), process=False)
        if out is None:
            out = trimesh.boolean.union(meshes, engine="manifold")
            if out.is_watertight:
                cache.store("union", key, tag, {"vertices": np.asarray(out.vertices, dtype=np.float64),
                                                "faces": np.asarray(out.faces, dtype=np.int64)})
    if not out.is_watertight:
        raise ValueError("the union of the primitives is not watertight")
    return out


def mesh_key(mesh: trimesh.Trimesh, **settings) -> str:
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(repr(sorted(settings.items())).encode())
    return h.hexdigest()


_EXTENTS: OrderedDict[str, tuple[float, float, float]] = OrderedDict()


def oriented_extents(mesh: trimesh.Trimesh) -> tuple[float, float, float]:
    """The extents of the mesh's oriented bounding box (trimesh's `bounding_box_oriented`), memoised by its
    geometry (and in the disk cache): a scene's meshes are built anew for every plan, and the box costs a convex
    hull each."""
    key = mesh_key(mesh)
    out = _EXTENTS.pop(key, None)
    if out is None:
        from affpddl import cache

        z = cache.load("obb", key, _code_tag())
        e = None if z is None else z.get("extents")
        if e is not None and e.shape == (3,) and e.dtype == np.float64 and np.isfinite(e).all():
            out = tuple(float(x) for x in e)
        else:
            out = tuple(float(e) for e in mesh.bounding_box_oriented.primitive.extents)
            cache.store("obb", key, _code_tag(), {"extents": np.array(out, dtype=np.float64)})
    _EXTENTS[key] = out
    while len(_EXTENTS) > 1024:
        del _EXTENTS[next(iter(_EXTENTS))]
    return out


_CACHE: OrderedDict[str, PartAnalysis] = OrderedDict()
_CACHE_SIZE = 256
_STATS = {"hits": 0, "misses": 0}


def clear_cache() -> None:
    _CACHE.clear()
    _STATS.update(hits=0, misses=0)


def cache_info() -> dict:
    from affpddl import cache

    folder = cache.directory()
    return {**_STATS, "size": len(_CACHE), "disk": None if folder is None else str(folder)}


def _code_tag() -> str:
    """What a stored analysis depends on besides the mesh and the settings: this code and the libraries'."""
    from affpddl import cache

    from . import superquadric

    return cache.code_tag((__file__, superquadric.__file__), ("coacd", "numpy", "trimesh", "scipy", "manifold3d"))


_SQ_FLOATS = ("sizes", "shape", "translation")


def _load(mesh, key: str, settings: dict) -> PartAnalysis | None:
    """A stored analysis, or None (no disk cache, no entry, or one unreadable: then it is computed again)."""
    import time

    from affpddl import cache

    t0 = time.perf_counter()
    z = cache.load("parts", key, _code_tag())
    if z is None:
        return None
    try:
        parts = []
        for i in range(int(z["n"])):
            sq = Superquadric(*(tuple(float(x) for x in z[f"{i}.{f}"]) for f in _SQ_FLOATS),
                              tuple(tuple(float(x) for x in row) for row in z[f"{i}.rotation"]),
                              float(z[f"{i}.cost"]), float(z[f"{i}.rms"]), int(z[f"{i}.nfev"]))
            parts.append(Part(np.asarray(z[f"{i}.vertices"], dtype=np.float64), np.asarray(z[f"{i}.faces"], dtype=np.int64),
                              np.asarray(z[f"{i}.points"], dtype=np.float64), sq))
    except (KeyError, ValueError, TypeError, IndexError):
        return None
    return PartAnalysis(key, mesh, tuple(parts), time.perf_counter() - t0, settings)


def _store(result: PartAnalysis) -> None:
    """Write the analysis to the disk cache (atomically; a folder that cannot be written only costs the cache)."""
    from affpddl import cache

    arrays: dict[str, np.ndarray] = {"n": np.array(len(result.parts))}
    for i, part in enumerate(result.parts):
        sq = part.superquadric
        arrays.update({f"{i}.vertices": np.asarray(part.vertices), f"{i}.faces": np.asarray(part.faces),
                       f"{i}.points": np.asarray(part.points), f"{i}.rotation": np.asarray(sq.rotation, float),
                       f"{i}.cost": np.array(sq.cost), f"{i}.rms": np.array(sq.rms), f"{i}.nfev": np.array(sq.nfev)})
        arrays.update({f"{i}.{f}": np.asarray(getattr(sq, f), float) for f in _SQ_FLOATS})
    cache.store("parts", result.key, _code_tag(), arrays)


def _decompose(mesh: trimesh.Trimesh, threshold: float, max_parts: int, mcts_iterations: int,
               mcts_nodes: int) -> list[tuple[np.ndarray, np.ndarray]]:
    import coacd

    coacd.set_log_level("error")
    cm = coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32))
    parts = coacd.run_coacd(cm, threshold=threshold, max_convex_hull=max_parts, seed=0,
                            mcts_iterations=mcts_iterations, mcts_nodes=mcts_nodes,
                            preprocess_mode="off" if mesh.is_watertight else "auto")
    out = [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]
    # a stable order, independent of CoACD's: by centroid, lexicographically
    out.sort(key=lambda vf: tuple(np.round(vf[0].mean(axis=0), 6)))
    return out


def analyse_parts(
    mesh: trimesh.Trimesh,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    max_parts: int = 16,
    mcts_iterations: int = MCTS_ITERATIONS,
    mcts_nodes: int = MCTS_NODES,
    points_per_part: int = DEFAULT_POINTS,
    noise: float = 0.0,
    seed: int = 0,
    use_cache: bool = True,
) -> PartAnalysis:
    """Decompose `mesh` into convex parts and fit a superquadric to `points_per_part` points sampled on each
    part's surface (plus Gaussian `noise`, m, for tests). Deterministic for a given `seed`."""
    import time

    settings = dict(threshold=threshold, max_parts=max_parts, mcts_iterations=mcts_iterations, mcts_nodes=mcts_nodes, points=points_per_part, noise=noise, seed=seed)
    key = mesh_key(mesh, **settings)
    if use_cache and key in _CACHE:
        _STATS["hits"] += 1
        _CACHE.move_to_end(key)
        return _CACHE[key]
    if use_cache:
        result = _load(mesh, key, settings)
        if result is not None:
            _STATS["hits"] += 1
            _CACHE[key] = result
            while len(_CACHE) > _CACHE_SIZE:
                _CACHE.popitem(last=False)
            return result
    _STATS["misses"] += 1
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    parts = []
    for i, (v, f) in enumerate(_decompose(mesh, threshold, max_parts, mcts_iterations, mcts_nodes)):
        hull = trimesh.Trimesh(v, f, process=True)
        pts, _ = trimesh.sample.sample_surface(hull, points_per_part, seed=seed + i)
        if noise:
            pts = pts + rng.normal(scale=noise, size=pts.shape)
        parts.append(Part(np.asarray(hull.vertices), np.asarray(hull.faces), pts, fit_superquadric(pts)))
    result = PartAnalysis(key, mesh, tuple(parts), time.perf_counter() - t0, settings)
    if use_cache:
        _CACHE[key] = result
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
        _store(result)
    return result
