"""Packages talk through public names: no module reads a private member (`obj._name`, `getattr(obj, "_name")`)
or imports a private name (`from affpddl.x import _name`) that its own package does not define.

The executor (affpddl.sim), the commands (cli, api, evaluate) and the planner hold objects of the geometry layer
(the backend, the robot model, the hand, the scene's world); what they may use of them is the public interface.
Each package's own private names are found in its syntax trees (a def or class named `_x`, any `..._x = `
assignment, a module-level or local name, a parameter); a private attribute read that is none of them belongs to
another package's object.  The check reads names, not types: a package that defines a `_x` of its own and
reads another package's object's `_x` passes unseen (a limit of any check without types; the names are few).

Library internals some module must use are listed in ALLOWED with the reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "affpddl"

# (package, name): a library's own member, used where it has no public equivalent
ALLOWED = {
    ("affpddl.grammar", "_load_from_dict"),  # lark: rebuilding a parser from its cached tables (grammar/tables.py)
    ("affpddl.semattach", "_replace"),  # a NamedTuple's public copy-with-changes method (the name is the API)
}


def package_of(path: Path, root: Path) -> str:
    return ".".join(path.relative_to(root.parent).with_suffix("").parts[:2])


def defined(trees: list[ast.AST]) -> set[str]:
    """Every name the trees define: functions, classes, stored attributes, assigned names, parameters."""
    out: set[str] = set()
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                out.add(node.name)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, (ast.Store, ast.Del)):
                out.add(node.attr)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                out.add(node.id)
            elif isinstance(node, ast.arg):
                out.add(node.arg)
            elif isinstance(node, ast.ImportFrom):
                out.update(alias.asname or alias.name for alias in node.names)
    return out


def private(name: str) -> bool:
    return name.startswith("_") and not name.endswith("__")


def foreign_private_uses(package: str, sources: dict[str, ast.AST]) -> list[str]:
    """'file:line: text' for each private name `package`'s modules (file -> tree) use without defining it."""
    own = defined(list(sources.values()))
    bad = []
    for where, tree in sources.items():
        for node in ast.walk(tree):
            name = None
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
                name = node.attr
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id in ("getattr", "hasattr", "setattr") and len(node.args) >= 2
                  and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str)):
                name = node.args[1].value
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                if not (node.module + ".").startswith(package + "."):
                    bad += [f"{where}:{node.lineno}: from {node.module} import {alias.name}"
                            for alias in node.names if private(alias.name)]
                continue
            if name and private(name) and name not in own and (package, name) not in ALLOWED:
                bad.append(f"{where}:{node.lineno}: {ast.unparse(node)}")
    return sorted(bad, key=lambda text: (text.split(":")[0], int(text.split(":")[1])))


def packages(root: Path) -> dict[str, dict[str, ast.AST]]:
    out: dict[str, dict[str, ast.AST]] = {}
    for path in sorted(root.rglob("*.py")):
        where = str(path.relative_to(root.parent))
        out.setdefault(package_of(path, root), {})[where] = ast.parse(path.read_text(encoding="utf-8"), where)
    return out


def test_no_package_uses_another_packages_private_names():
    found = packages(ROOT)
    assert "affpddl.sim" in found and "affpddl.semattach" in found, "the walk found no packages"
    bad = [line for package, sources in sorted(found.items()) for line in foreign_private_uses(package, sources)]
    assert bad == []


def test_the_check_finds_a_private_read_an_import_and_a_getattr():
    executor = ast.parse(
        "from affpddl.semattach.backend import _Memo\n"
        "class Executor:\n"
        "    def __init__(self, backend):\n"
        "        self._backend = backend\n"
        "    def run(self, world):\n"
        "        tool = self._backend._with_tool\n"
        "        return getattr(world.robot, '_attached'), self._backend\n")
    bad = foreign_private_uses("affpddl.sim", {"sim/x.py": executor})
    assert bad == ["sim/x.py:1: from affpddl.semattach.backend import _Memo",
                   "sim/x.py:6: self._backend._with_tool",
                   "sim/x.py:7: getattr(world.robot, '_attached')"]
    # its own private members, read through any name, are the package's business
    own = ast.parse("class W:\n    def __init__(self):\n        self._names = {}\n\ndef f(sim):\n    return sim._names\n")
    assert foreign_private_uses("affpddl.sim", {"sim/w.py": own}) == []
