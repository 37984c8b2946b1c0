"""Which collision pairs of the arm can be in collision at q: collisions.PairScreen's answer, compiled.

`candidates(screen, model, frame_id, q, gdata, fixed_key, data)` answers what `screen.candidates(gdata,
fixed_key, data)` answers (the indices, in order, of the pairs whose world axis-aligned boxes come within the
screen's reach of each other), the joints' boxes computed by the compiled kinematics (the model's packed chain,
FK from q) instead of from Pinocchio's data: a few microseconds where numpy takes ~100.  The fixed geometries'
boxes are the screen's own (recomputed by `PairScreen.refresh` when fixed_key changes).  Checking only these pairs,
in order, answers a collision query as checking every pair does (PairScreen's docstring says why), so a caller may
use it at any number of pairs.  Without the compiled path (dls.native() false, or a model the chain cannot
hold) it is the screen's Python answer, which needs Pinocchio's placements of `data` updated at q.
"""

from __future__ import annotations

import weakref

import numpy as np

from .chain import _ik, chain
from .dls import native

__all__ = ["available", "candidates"]


def available(model, frame_id: int) -> bool:
    """Whether `candidates` runs compiled for this model (a cheap broadphase at any number of pairs)."""
    return native() and chain(model, frame_id).packed is not None


class _Tables:
    """A PairScreen's tables packed for _ik.near: the joints' local boxes and the pairs of each table cell (fixed
    for the screen), the fixed geometries' world boxes and near static pairs (repacked when they change)."""

    def __init__(self, screen) -> None:
        rows = len(screen.joints)
        per_row = np.column_stack([np.asarray(screen.joints, dtype=float).reshape(-1, 1),
                                   screen.j_centre.reshape(-1, 3), screen.j_half.reshape(-1, 3)])
        self.layout = np.ascontiguousarray(np.concatenate([
            [float(rows)], per_row.ravel(), np.asarray(screen._start, dtype=float),
            np.asarray(screen._end, dtype=float), np.asarray(screen._order, dtype=float)]), dtype=float)
        self.npairs = len(screen.p_a)
        self.fixed: np.ndarray | None = None

    def pack_fixed(self, screen) -> None:
        nf = len(screen.fixed)
        static = np.flatnonzero(screen.static_near)
        self.fixed = np.ascontiguousarray(np.concatenate([
            [float(nf), screen.reach], screen.lo[:nf].ravel(), screen.hi[:nf].ravel(), [float(len(static))],
            static.astype(float)]), dtype=float)


_TABLES: "weakref.WeakKeyDictionary[object, _Tables]" = weakref.WeakKeyDictionary()


def candidates(screen, model, frame_id: int, q: np.ndarray, gdata, fixed_key, data) -> list[int]:
    """The pairs of `screen` that can be in collision at q, in order (module docstring).  Pinocchio's geometry
    placements of `gdata` must be current (the fixed geometries' boxes are read from them when fixed_key changes)."""
    if not available(model, frame_id):
        return screen.candidates(gdata, fixed_key, data)
    tables = _TABLES.get(screen)
    if tables is None:
        tables = _TABLES[screen] = _Tables(screen)
    if screen.refresh(gdata, fixed_key) or tables.fixed is None:
        tables.pack_fixed(screen)
    return _ik.near(chain(model, frame_id).packed, np.ascontiguousarray(q, dtype=float), tables.layout,
                    tables.fixed, tables.npairs)
