"""The opt-in on-disk cache of shape analyses (`affpddl plan --cache-dir`, shapes.parts.set_disk_cache).

A stored analysis is read back exactly (the same arrays, the same superquadric numbers), so the descriptor
and every answer built on it are the same as when it is computed; without the option nothing is stored.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from affpddl.semattach.shapes import parts
from affpddl.semattach.shapes.predicates import Thresholds, _describe


def _hook():
    shaft = trimesh.creation.box((0.30, 0.02, 0.02))
    hook = trimesh.creation.box((0.02, 0.08, 0.02))
    hook.apply_translation((0.14, 0.04, 0.0))
    return parts.union_primitives([shaft, hook])


def _same(a: parts.PartAnalysis, b: parts.PartAnalysis) -> None:
    assert a.key == b.key and len(a.parts) == len(b.parts)
    for p, q in zip(a.parts, b.parts):
        for f in ("vertices", "faces", "points"):
            x, y = getattr(p, f), getattr(q, f)
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
        assert p.superquadric == q.superquadric


@pytest.fixture
def disk(tmp_path):
    """The disk cache on in tmp_path, the memory cache empty; both reset afterwards."""
    parts.set_disk_cache(tmp_path)
    parts.clear_cache()
    yield tmp_path
    parts.set_disk_cache(None)
    parts.clear_cache()


def test_a_stored_analysis_reads_back_exactly(disk):
    mesh = _hook()
    computed = parts.analyse_parts(mesh)
    files = list(disk.glob("parts-*.npz"))
    assert len(files) == 1 and computed.key in files[0].name
    parts.clear_cache()  # a new process: only the file is left
    read = parts.analyse_parts(mesh.copy())
    assert parts.cache_info()["misses"] == 0
    _same(computed, read)
    assert _describe(mesh, computed, Thresholds()) == _describe(mesh, read, Thresholds())


def test_an_unreadable_file_is_computed_again(disk):
    mesh = _hook()
    first = parts.analyse_parts(mesh)
    (path,) = disk.glob("parts-*.npz")
    path.write_bytes(b"not an npz file")
    parts.clear_cache()
    again = parts.analyse_parts(mesh)
    assert parts.cache_info()["misses"] == 1
    np.load(path)  # rewritten whole
    _same(first, again)


def test_nothing_is_stored_without_the_option(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    parts.clear_cache()
    parts.analyse_parts(_hook())
    parts.clear_cache()
    assert parts.cache_info()["disk"] is None and not list(tmp_path.iterdir())
