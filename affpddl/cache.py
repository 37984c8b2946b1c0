"""The analysis cache: per-geometry results kept on disk by content hash, reused by every later command.

Where (`directory()`):

- `$AFFPDDL_CACHE_DIR` when it is set: that folder, or no disk cache at all when it is empty or `off`;
- otherwise `$XDG_CACHE_HOME/affpddl` (the XDG base-directory rule), or `~/.cache/affpddl` without it.

`disable()` turns the disk cache off for the rest of the process (`--no-cache` on a command); then nothing is read
or written outside the files a command is given.

An entry is one file, `<dir>/<kind>-<key>-<tag>.npz` (or `.json`, `load_json`/`store_json`): `kind` names what is stored (`parts`: a tool's convex parts
and superquadrics), `key` is a hash of the input geometry and the settings, `tag` a digest of the code that
computes it and of the versions of the libraries it calls (`code_tag`), so that a changed analysis never reads an
old entry.  The format is NumPy's `.npz` of plain arrays, read with `allow_pickle=False`, or JSON: no entry can make the
reader run code.  Every entry also stores its own kind, key and tag; a file that cannot be read, or whose stored
names differ from its file name (a truncated, corrupt or foreign file), is ignored, and the caller computes the
result again and writes it anew.

Writes are atomic: each writer writes a temporary file of its own (a unique name in the same folder) and renames
it over the entry (`os.replace`), so a reader sees a whole entry or none, and several processes (evaluate
workers) writing the same entry at once each leave a whole file, of the same content.  A folder that cannot be
created or written costs only the cache: nothing fails.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["ENV", "directory", "disable", "enabled", "code_tag", "entry_path", "load", "store", "load_json",
           "store_json"]

ENV = "AFFPDDL_CACHE_DIR"
FORMAT = 1  # of the entries this module writes; part of every tag

_STATE = {"disabled": False}


def directory() -> Path | None:
    """The cache folder now in force (it may not exist yet), or None when the disk cache is off."""
    if _STATE["disabled"]:
        return None
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip() in ("", "off") else Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if xdg and os.path.isabs(xdg):  # the spec: a relative value is invalid and ignored
        return Path(xdg) / "affpddl"
    return Path.home() / ".cache" / "affpddl"


def enabled() -> bool:
    return directory() is not None


def disable(flag: bool = True) -> None:
    """No disk cache for the rest of this process (`--no-cache`); `disable(False)` restores the default."""
    _STATE["disabled"] = flag


_TAGS: dict[tuple, str] = {}


def code_tag(files: tuple[str | Path, ...], dists: tuple[str, ...]) -> str:
    """A digest of `files` (the analysis code) and of the installed versions of `dists`, with this format."""
    k = (tuple(str(f) for f in files), dists)
    if k not in _TAGS:
        h = hashlib.sha1(f"format={FORMAT};".encode())
        for f in files:
            h.update(Path(f).read_bytes())
        if dists:  # importlib.metadata costs ~30 ms to import: not on the path of `check`
            from importlib.metadata import PackageNotFoundError, version
        for dist in dists:
            try:
                h.update(f"{dist}={version(dist)};".encode())
            except PackageNotFoundError:
                h.update(f"{dist}=?;".encode())
        _TAGS[k] = h.hexdigest()[:16]
    return _TAGS[k]


def entry_path(kind: str, key: str, tag: str, suffix: str = ".npz") -> Path | None:
    """Where the entry is or would be, or None when the disk cache is off."""
    folder = directory()
    return None if folder is None else folder / f"{kind}-{key}-{tag}{suffix}"


def load(kind: str, key: str, tag: str):
    """The stored arrays (a dict of name -> ndarray), or None: no disk cache, no entry, or one that is not
    whole and ours (unreadable, truncated, or naming another kind, key or tag)."""
    import numpy as np

    path = entry_path(kind, key, tag)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            if not isinstance(z, np.lib.npyio.NpzFile):
                return None
            arrays = {name: z[name] for name in z.files}
        if [str(arrays.pop(f"__{n}__", "")) for n in ("kind", "key", "tag")] != [kind, key, tag]:
            return None
    except Exception:  # whatever a damaged file makes NumPy or zipfile raise: the entry is not used
        return None
    return arrays


def store(kind: str, key: str, tag: str, arrays: dict) -> bool:
    """Write the entry atomically; False when it could not be written (the cache is then only slower)."""
    import numpy as np

    data = {name: np.asarray(a) for name, a in arrays.items()}
    if any(a.dtype == object for a in data.values()):
        raise TypeError("a cache entry holds plain arrays only (no objects: they would need pickle)")
    data.update({"__kind__": np.array(kind), "__key__": np.array(key), "__tag__": np.array(tag)})
    return _write(entry_path(kind, key, tag), lambda f: np.savez(f, **data))


def load_json(kind: str, key: str, tag: str):
    """The stored JSON value, or None (no disk cache, no entry, or one that is not whole and ours)."""
    import json

    path = entry_path(kind, key, tag, ".json")
    if path is None or not path.is_file():
        return None
    try:
        with open(path, encoding="utf-8") as f:
            entry = json.load(f)
        if not isinstance(entry, dict) or [entry.get(n) for n in ("kind", "key", "tag")] != [kind, key, tag]:
            return None
        return entry.get("value")
    except (OSError, ValueError, RecursionError):
        return None


def store_json(kind: str, key: str, tag: str, value) -> bool:
    """Write a JSON value as the entry, atomically; False when it could not be written."""
    import json

    text = json.dumps({"kind": kind, "key": key, "tag": tag, "value": value}, separators=(",", ":"))
    return _write(entry_path(kind, key, tag, ".json"), lambda f: f.write(text.encode("utf-8")))


def _write(path: Path | None, write) -> bool:
    """`write(f)` into a temporary file of this writer's own beside `path`, then renamed over it."""
    if path is None:
        return False
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
        return True
    except OSError:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False
