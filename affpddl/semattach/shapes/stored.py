"""Tool descriptors kept in the analysis cache (affpddl.cache): `describe_tool`'s answer for a mesh, its analysis
and thresholds, stored as JSON and read back as the same dataclasses.

    load(key) -> ToolDescriptor | None        None: no disk cache, no entry, or one that does not decode
    store(key, descriptor) -> ToolDescriptor  the descriptor as it reads back (the one to use: see below)

The JSON is the dataclasses' fields by name, tuples as lists, floats written by `repr` (so read back exactly),
None as null.  Decoding follows the dataclasses' type hints and checks every value's kind; anything else (a
truncated, foreign or older entry) is not used, and the descriptor is computed again.  What `store` returns is the
decoded entry, not the computed object: a NumPy scalar in a field comes back a Python number, so a run that
computes the descriptor and one that reads it answer with the same objects.  The entry's tag is a digest of the
descriptor code and the analysis code under it, and of the libraries' versions (`cache.code_tag`).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["load", "store", "encode", "decode"]

KIND = "descriptor"


def _tag() -> str:
    from affpddl import cache

    here = Path(__file__).parent
    files = tuple(here / f for f in ("predicates.py", "ends.py", "parts.py", "superquadric.py", "stored.py"))
    return cache.code_tag(files, ("coacd", "numpy", "trimesh", "scipy", "manifold3d"))


def encode(x):
    """A JSON value of a descriptor (or any of its fields)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: encode(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, (tuple, list)):
        return [encode(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)
    if x is None or isinstance(x, str):
        return x
    raise TypeError(f"a descriptor field of type {type(x).__name__} has no JSON form")


@lru_cache(maxsize=None)
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def decode(tp, v):
    """The value of type `tp` (a dataclass, tuple[...], X | None, float, int, bool, str) from its JSON `v`;
    ValueError when `v` does not have that form."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if v is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return decode(inner, v)
    if dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            raise ValueError(f"{tp.__name__}: not an object")
        hints = _hints(tp)
        names = [f.name for f in dataclasses.fields(tp)]
        if set(v) != set(names):
            raise ValueError(f"{tp.__name__}: fields {sorted(v)}")
        return tp(**{n: decode(hints[n], v[n]) for n in names})
    if origin is tuple:
        if not isinstance(v, list):
            raise ValueError("not a list")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(decode(args[0], e) for e in v)
        if len(args) != len(v):
            raise ValueError("a tuple of the wrong length")
        return tuple(decode(a, e) for a, e in zip(args, v))
    if tp is bool:
        if not isinstance(v, bool):
            raise ValueError("not a bool")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError("not an int")
        return v
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError("not a number")
        return float(v)
    if tp is str:
        if not isinstance(v, str):
            raise ValueError("not a string")
        return v
    raise ValueError(f"no JSON form for {tp!r}")


def load(key: str):
    """The stored descriptor under `key`, or None."""
    from affpddl import cache

    from .predicates import ToolDescriptor

    value = cache.load_json(KIND, key, _tag())
    if value is None:
        return None
    try:
        return decode(ToolDescriptor, value)
    except (ValueError, TypeError, KeyError):
        return None


def store(key: str, descriptor):
    """Store the descriptor under `key` (when the disk cache is on) and return it as it reads back."""
    from affpddl import cache

    from .predicates import ToolDescriptor

    value = encode(descriptor)
    cache.store_json(KIND, key, _tag(), value)
    return decode(ToolDescriptor, value)
