"""The built-in relations of RelationTuples (thesis §4.2, §5.1).

- `equality`:  the disposition equals the parameter, `(?o pose equality ?p)`.
- `existence`: the disposition exists, `(?r hook existence)`; `exists` is accepted as a synonym.
- `unknown`:   the disposition changes in a way that is not known in advance.
- `affinh`:    affordance inheritance: the end effector inherits the static
               properties of the parameter, `(?r eeconfig affinh ?t)` (Augment).

Any other relation (f_sl, reachable, ...) is declared in `(:relations ...)` and
may be bound to an evaluator in `(:attachments ...)`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class BuiltinRelation:
    name: str
    params: int | None  # how many parameters a tuple gives it; None: any number
    summary: str


BUILTIN_RELATIONS: dict[str, BuiltinRelation] = {
    r.name: r
    for r in (
        BuiltinRelation("equality", 1, "the disposition equals the parameter"),
        BuiltinRelation("existence", 0, "the disposition exists"),
        BuiltinRelation("unknown", None, "the disposition changes in a way not known in advance"),
        BuiltinRelation("affinh", 1, "the end effector inherits the parameter's static properties"),
    )
}
_SYNONYMS = {"exists": "existence"}


def builtin_relation(name: str) -> BuiltinRelation | None:
    key = name.lower()
    return BUILTIN_RELATIONS.get(_SYNONYMS.get(key, key))
