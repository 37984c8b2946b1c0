"""The packages of affpddl import one way: every import (at a module's top or inside a function) of every module
under affpddl/ is read from its syntax tree, and an import of a higher layer, or a cycle between packages of one
layer, fails.

The layers, lowest first (a package may import its own layer's other packages, without a cycle, and any lower one):

    0  affpddl (its __init__), affpddl.exitcodes, affpddl.diagnostics    messages, exit codes
    1  affpddl.grammar                                                  the parser and its syntax tree
    2  affpddl.model                                                    the checked model, scene, state, registry
    3  affpddl.frontend, affpddl.export, affpddl.validate               load a file pair; plain PDDL; plan checking
    4  affpddl.bt                                                       behaviour trees: model, ticking, XML
    5  affpddl.semattach                                                the geometry behind the attachments
    6  affpddl.planner                                                  grounding, regression, expansion, trees
    7  affpddl.sim                                                      the executor in PyBullet, rendering
    8  affpddl.cli, affpddl.__main__, affpddl.api, affpddl.evaluate     the commands and the Python API

A package here is affpddl's direct subpackage or top-level module (affpddl.semattach.shapes belongs to
affpddl.semattach); a new one must be given its layer in LAYERS.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "affpddl"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("affpddl", "affpddl.exitcodes", "affpddl.diagnostics"),
    ("affpddl.grammar",),
    ("affpddl.model",),
    ("affpddl.frontend", "affpddl.export", "affpddl.validate"),
    ("affpddl.bt",),
    ("affpddl.semattach",),
    ("affpddl.planner",),
    ("affpddl.sim",),
    ("affpddl.cli", "affpddl.__main__", "affpddl.api", "affpddl.evaluate"),
)
LAYER = {package: k for k, layer in enumerate(LAYERS) for package in layer}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def package_of(module: str) -> str:
    """affpddl.X for any module at or below affpddl.X; affpddl itself for its __init__."""
    return ".".join(module.split(".")[:2])


def imported(module: str, is_package: bool, tree: ast.AST) -> list[tuple[str, int]]:
    """The affpddl modules `module` imports (absolute names) with the line of each import."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package (itself, for an __init__)
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((name, node.lineno))
    return [(name, line) for name, line in out if name == "affpddl" or name.startswith("affpddl.")]


def edges(root: Path) -> list[tuple[str, str, str]]:
    """(importing package, imported package, 'file:line') for every import between two packages."""
    out = []
    for path in sorted(root.rglob("*.py")):
        module = module_name(path, root)
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for name, line in imported(module, path.name == "__init__.py", tree):
            a, b = package_of(module), package_of(name)
            if a != b:
                out.append((a, b, f"{path.relative_to(root.parent)}:{line}"))
    return out


def violations(found: list[tuple[str, str, str]], layer: dict[str, int]) -> list[str]:
    """Upward imports, packages without a layer, and cycles between packages of one layer."""
    bad = []
    for a, b, where in found:
        for p in (a, b):
            if p not in layer:
                bad.append(f"{where}: {p} has no layer in LAYERS")
        if a in layer and b in layer and layer[b] > layer[a]:
            bad.append(f"{where}: {a} (layer {layer[a]}) imports {b} (layer {layer[b]}), a higher layer")
    graph: dict[str, set[str]] = {}
    for a, b, _ in found:
        graph.setdefault(a, set()).add(b)
    for start in sorted(graph):  # a cycle through `start`: a path from one of its imports back to it
        seen, todo = set(), [(n, [start, n]) for n in sorted(graph[start])]
        while todo:
            node, path = todo.pop()
            if node == start:
                bad.append("cycle between packages: " + " -> ".join(path))
                break
            if node in seen:
                continue
            seen.add(node)
            todo += [(n, path + [n]) for n in sorted(graph.get(node, ()))]
    return sorted(set(bad))


def test_every_import_goes_down_or_across_without_a_cycle():
    found = edges(ROOT)
    assert found, "no imports between packages found: the walk is broken"
    assert violations(found, LAYER) == []


def test_semattach_needs_nothing_above_the_model_and_the_model_nothing_of_geometry():
    # the two cycles of the past, named: the state the evaluators read and the URDF scan live in affpddl.model
    found = edges(ROOT)
    assert not [e for e in found if e[0] == "affpddl.semattach" and e[1] in ("affpddl.planner", "affpddl.sim")]
    assert not [e for e in found if e[0] == "affpddl.model" and e[1] != "affpddl.diagnostics"
                and LAYER[e[1]] >= LAYER["affpddl.model"]]


@pytest.mark.parametrize("found, message", [
    ([("affpddl.model", "affpddl.semattach", "m.py:3")], "imports affpddl.semattach (layer 5), a higher layer"),
    ([("affpddl.frontend", "affpddl.export", "f.py:1"), ("affpddl.export", "affpddl.frontend", "e.py:2")],
     "cycle between packages: affpddl.export -> affpddl.frontend -> affpddl.export"),
    ([("affpddl.sim", "affpddl.newthing", "s.py:9")], "affpddl.newthing has no layer"),
])
def test_the_check_finds_an_upward_import_a_cycle_and_an_unplaced_package(found, message):
    assert any(message in v for v in violations(found, LAYER))


def test_relative_imports_are_resolved_from_the_module_package():
    tree = ast.parse("from .parts import Part\nfrom . import superquadric\nfrom ..kinematics import coal\n")
    names = [n for n, _ in imported("affpddl.semattach.shapes.predicates", False, tree)]
    assert names == ["affpddl.semattach.shapes.parts", "affpddl.semattach.shapes",
                     "affpddl.semattach.kinematics"]
    names = [n for n, _ in imported("affpddl.semattach.shapes", True, ast.parse("from .parts import Part\n"))]
    assert names == ["affpddl.semattach.shapes.parts"]
