"""lark's LALR tables for the grammar, kept in the analysis cache (affpddl.cache) so a command does not rebuild them.

Building the parser from `pddl.lark` (lark's grammar compiler and LALR construction) takes about 90 ms; loading
its serialized tables about 10 ms.  lark's own `cache=` option pickles the parser to a file in the temporary
folder, which any user of the machine can write: a pickle read from there could run anyone's code.  Here the
tables (lark's `memo_serialize`: plain strings, numbers, lists, tuples and dicts) are written as JSON — dicts with
non-string keys and tuples tagged, so they read back as they were — in a cache entry keyed by the grammar's text
and the parser options and tagged with lark's version and this module.  A missing or unreadable entry, or one
whose tables lark does not accept, means the parser is built from the grammar and the entry written anew; with the
cache off it is simply built.
"""

from __future__ import annotations

import hashlib
import json

__all__ = ["load_parser"]


def _plain(x):
    """The tables as JSON-safe values: tuples and dicts with other than string keys tagged."""
    if x is None or isinstance(x, bool):
        return x
    if isinstance(x, str):
        return str(x)  # lark's Token is a str subclass
    if isinstance(x, int):
        return int(x)
    if isinstance(x, float):
        return float(x)
    if isinstance(x, tuple):
        return {"__tuple__": [_plain(v) for v in x]}
    if isinstance(x, list):
        return [_plain(v) for v in x]
    if isinstance(x, dict):
        if all(type(k) is str for k in x):
            if "__tuple__" in x or "__items__" in x:
                raise TypeError("a reserved key in lark's tables")
            return {k: _plain(v) for k, v in x.items()}
        return {"__items__": [[_plain(k), _plain(v)] for k, v in x.items()]}
    raise TypeError(f"{type(x).__name__} in lark's tables")


def _restore(d: dict):
    if len(d) == 1 and "__tuple__" in d:
        return tuple(d["__tuple__"])
    if len(d) == 1 and "__items__" in d:
        return {(tuple(k) if isinstance(k, list) else k): v for k, v in d["__items__"]}
    return d


def load_parser(grammar: str, build, **options):
    """The Lark parser for `grammar`: from the cache when it holds it, else `build(grammar, **options)` (and stored).
    `options` are Lark's; `transformer` and `lexer_callbacks` are passed on, not stored."""
    import lark
    from lark import Lark
    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    from affpddl import cache

    runtime = {k: options[k] for k in ("transformer", "lexer_callbacks") if k in options}
    stored = {k: v for k, v in options.items() if k not in runtime}
    key = hashlib.sha256((grammar + "\0" + repr(sorted(stored.items()))).encode()).hexdigest()[:40]
    tag = cache.code_tag((__file__,), ()) + "-lark" + lark.__version__ if cache.enabled() else ""
    entry = cache.load_json("lalr", key, tag) if tag else None
    if isinstance(entry, str):
        try:
            data, memo = json.loads(entry, object_hook=_restore)
            return Lark._load_from_dict(data, memo, **runtime)
        except Exception:  # a damaged or foreign entry: built again below, and rewritten
            pass
    parser = build(grammar, **options)
    if tag:
        try:
            data, memo = parser.memo_serialize([TerminalDef, Rule])
            data = dict(data, options={k: v for k, v in data["options"].items() if k not in runtime})
            text = json.dumps(_plain((data, memo)), separators=(",", ":"))
        except (TypeError, ValueError):  # lark's tables not plain data in this version: not cached
            return parser
        cache.store_json("lalr", key, tag, text)
    return parser
