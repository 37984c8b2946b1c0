"""The analysis cache (affpddl.cache) and the shape analyses kept in it (shapes.parts).

A stored analysis is read back exactly (the same arrays, the same superquadric numbers), so the descriptor
and every answer built on it are the same as when it is computed.  A damaged, foreign or pickled entry is
ignored and written anew; writers racing on one entry leave a whole file; with the cache off (AFFPDDL_CACHE_DIR
empty or `off`, or `--no-cache`) nothing is stored.  The folder follows AFFPDDL_CACHE_DIR, else XDG.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

from affpddl import cache
from affpddl.semattach.shapes import parts
from affpddl.semattach.shapes.predicates import Thresholds, _describe

ROOT = Path(__file__).resolve().parents[1]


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
def disk(tmp_path, monkeypatch):
    """The disk cache in tmp_path/cache, the memory cache empty; both reset afterwards."""
    folder = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV, str(folder))
    parts.clear_cache()
    parts._EXTENTS.clear()
    yield folder
    parts.clear_cache()
    parts._EXTENTS.clear()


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


def test_a_stored_descriptor_reads_back_exactly_and_a_damaged_one_is_computed_again(disk):
    from affpddl.semattach.shapes import predicates

    mesh = _hook()
    predicates._MEMO.clear()
    computed = predicates.describe_tool(mesh)
    (entry,) = disk.glob("descriptor-*.json")
    assert computed.hooks and computed == _describe(mesh, parts.analyse_parts(mesh), Thresholds())
    predicates._MEMO.clear()  # a new process: only the file is left
    read = predicates.describe_tool(mesh.copy())
    assert read == computed and repr(read) == repr(computed)  # the same numbers and the same Python types
    for damage in ('{"kind": "descriptor"', entry.read_text().replace('"length":', '"length":"x",', 1)):
        entry.write_text(damage)
        predicates._MEMO.clear()
        assert predicates.describe_tool(mesh) == computed  # not read: computed again and rewritten
        assert '"length":"x"' not in entry.read_text() and entry.read_text().endswith("}")
    predicates._MEMO.clear()


def test_a_union_and_an_oriented_box_read_back_exactly(disk):
    first = _hook()
    (entry,) = disk.glob("union-*.npz")
    extents = parts.oriented_extents(first)
    assert len(list(disk.glob("obb-*.npz"))) == 1
    parts._EXTENTS.clear()
    second = _hook()  # read from the entry
    assert second.vertices.tobytes() == first.vertices.tobytes() and second.faces.tobytes() == first.faces.tobytes()
    assert parts.oriented_extents(second) == extents
    entry.write_bytes(b"PK\x03\x04 truncated")
    third = _hook()  # computed again, the entry rewritten
    assert third.vertices.tobytes() == first.vertices.tobytes()
    assert cache.load("union", entry.name.split("-")[1], entry.name.split("-")[2][:-4]) is not None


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


def test_a_foreign_entry_under_the_right_name_is_ignored_and_rewritten(disk):
    mesh = _hook()
    first = parts.analyse_parts(mesh)
    (path,) = disk.glob("parts-*.npz")
    other = disk / "other.npz"
    os.replace(path, other)
    parts.analyse_parts(trimesh.creation.box((0.2, 0.03, 0.03)))  # another geometry's entry ...
    (moved,) = [p for p in disk.glob("parts-*.npz")]
    os.replace(moved, path)  # ... under this one's name
    parts.clear_cache()
    again = parts.analyse_parts(mesh)
    assert parts.cache_info()["misses"] == 1
    _same(first, again)
    parts.clear_cache()
    parts.analyse_parts(mesh)
    assert parts.cache_info()["misses"] == 0  # the entry was rewritten with this geometry's analysis


def test_a_pickled_entry_is_never_unpickled(disk, tmp_path):
    mesh = _hook()
    parts.analyse_parts(mesh)
    (path,) = disk.glob("parts-*.npz")
    marker = tmp_path / "UNPICKLED"
    evil = type("Evil", (), {"__reduce__": lambda self: (Path.write_text, (marker, "ran"))})
    key, tag = path.name.split("-")[1], path.name.split("-")[2][:-4]
    np.savez(path, __kind__=np.array("parts"), __key__=np.array(key), __tag__=np.array(tag), n=np.array(1),
             **{"0.vertices": np.array([evil()], dtype=object)})
    parts.clear_cache()
    parts.analyse_parts(mesh)
    assert parts.cache_info()["misses"] == 1 and not marker.exists()
    with pytest.raises(TypeError):
        cache.store("parts", key, tag, {"x": np.array([object()], dtype=object)})


WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    from affpddl import cache
    arrays = {"a": np.arange(200_000, dtype=np.float64)}
    for _ in range(int(sys.argv[1])):
        assert cache.store("race", "k", "t", arrays)
        got = cache.load("race", "k", "t")
        assert got is not None and got["a"].tobytes() == arrays["a"].tobytes(), "a partial entry was read"
""")


def test_concurrent_writers_leave_a_whole_entry(disk):
    env = {**os.environ, cache.ENV: str(disk), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, "15"], env=env, stderr=subprocess.PIPE, text=True)
             for _ in range(3)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    assert [p.name for p in disk.iterdir()] == ["race-k-t.npz"]  # no temporary file left behind
    assert cache.load("race", "k", "t")["a"].shape == (200_000,)


@pytest.mark.parametrize("value", ["", "off"])
def test_nothing_is_stored_with_the_cache_off(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(cache.ENV, value)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    parts.clear_cache()
    parts.analyse_parts(_hook())
    parts.clear_cache()
    assert parts.cache_info()["disk"] is None and not list(tmp_path.iterdir())


def test_disable_turns_the_cache_off_until_restored(disk):
    cache.disable()
    try:
        assert cache.directory() is None
        parts.analyse_parts(_hook())
    finally:
        cache.disable(False)
    assert cache.directory() == disk and not disk.exists()


def test_the_folder_follows_xdg_without_the_variable(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.ENV, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.directory() == tmp_path / "xdg" / "affpddl"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    assert cache.directory() == tmp_path / ".cache" / "affpddl"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache.directory() == tmp_path / ".cache" / "affpddl"
    monkeypatch.setenv(cache.ENV, str(tmp_path / "mine"))
    assert cache.directory() == tmp_path / "mine"


def test_an_unwritable_folder_costs_only_the_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(cache.ENV, str(blocker / "cache"))
    parts.clear_cache()
    assert len(parts.analyse_parts(_hook()).parts) >= 1
    parts.clear_cache()


def test_the_grammar_tables_are_cached_and_a_damaged_entry_rebuilt(disk, monkeypatch):
    from affpddl.frontend import load
    from affpddl.grammar import parser

    def fresh_load():
        monkeypatch.setattr(parser, "_parser", None)
        task = load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl")
        return [re.sub(r" at 0x[0-9a-f]+", "", repr(x)) for x in (task.domain, task.problem, task.diagnostics)]

    built = fresh_load()
    (entry,) = disk.glob("lalr-*.json")
    read = fresh_load()  # from the entry
    assert read == built
    entry.write_text('{"kind": "lalr", "key": "x"', encoding="utf-8")
    assert fresh_load() == built
    assert cache.load_json("lalr", *entry.name[len("lalr-"):-len(".json")].split("-", 1)) is not None  # rewritten
    text = entry.read_text(encoding="utf-8").replace('"__tuple__"', '"__tupl__"')  # well-formed, wrong tables
    entry.write_text(text, encoding="utf-8")
    assert fresh_load() == built
