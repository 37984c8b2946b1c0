"""An evaluation grid: its TOML specification, checked with positions, and its deterministic expansion.

`load_grid(path)` reads a grid file (docs/evaluate.md), checks every key and value, and returns a `Grid`;
any fault is a `DiagnosticError` of `FILE:LINE:COL: error: ...` diagnostics (exit 2), all found at once.
`Grid.cells()` expands it: every template instance × each of its families' members × placement × seed, each
a `Cell` with a stable id, taken in turn from each (template, family) pair so that a cell limit samples all.
`Cell.problem(k)` writes the cell's problem (k = 0) or its k-th perturbed start (tool and can moved by up to
±jitter_position and turned by up to ±jitter_yaw, drawn from the grid seed, the cell and k): the same file
and seed give the same text, byte for byte.

Range values: a number; a list of numbers (each one); or `{min = A, max = B, steps = N}` (N evenly spaced
values from A to B; N = 1 gives A).
"""

from __future__ import annotations

import glob as globbing
import hashlib
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity, Source, Span, did_you_mean
from affpddl.evaluate import templates as tp
from affpddl.evaluate.tomlpos import Positions, locate
from affpddl.evaluate.tools import KINDS, LIMITS, MAX_PARTS, PARAMS, Tool, make_tool

GRID_KEYS = {"name": "", "domain": None, "seeds": [0], "perturbations": 0, "jitter_position": 0.005,
             "jitter_yaw": 3.0, "timeout": 60.0, "deadline": 600.0, "replans": 2, "forced": True,
             "placements": ["table"]}
STRINGS = {"member", "glob"}  # family parameters that are names, not numbers


@dataclass(frozen=True)
class Family:
    name: str
    kind: str
    members: tuple[Tool, ...]


@dataclass(frozen=True)
class Template:
    name: str
    kind: str
    instances: tuple[dict, ...]  # the parameter values of each instance (defaults filled in)
    families: tuple[str, ...]
    span: Span | None = None  # where the template is, for errors about its instances


@dataclass(frozen=True)
class Cell:
    id: str
    template: Template
    instance: int
    params: dict
    tool: Tool
    placement: str
    seed: int
    grid: "Grid" = field(repr=False, compare=False)

    @property
    def modes(self) -> tuple[str, ...]:
        return tp.MODES[self.template.kind]

    def problem(self, k: int = 0) -> str:
        """The problem text of the cell (k = 0) or of its k-th perturbed start."""
        from affpddl.evaluate.scenes import problem_text

        return problem_text(self, k)

    def file_name(self, k: int = 0) -> str:
        return f"{self.id}.pddl" if k == 0 else f"{self.id}.p{k}.pddl"


@dataclass
class Grid:
    path: Path
    source: Source
    name: str
    domain: Path
    seeds: tuple[int, ...]
    perturbations: int
    jitter_position: float
    jitter_yaw: float
    timeout: float
    deadline: float
    replans: int
    forced: bool
    placements: tuple[str, ...]
    families: dict[str, Family]
    templates: list[Template]

    def cells(self) -> list[Cell]:
        """Every cell, taken in turn from each (template, family) pair in the file's order — within a pair:
        instances, members, placements, seeds — so that the first N cells (`--max-cells N`) sample every
        template and family."""
        groups: list[list[Cell]] = []
        for t in self.templates:
            for fname in t.families:
                group = []
                for i, params in enumerate(t.instances):
                    for tool in self.families[fname].members:
                        for placement in self.placements:
                            for seed in self.seeds:
                                cid = f"{t.name}-{i}.{tool.label}.{placement}.s{seed}"
                                group.append(Cell(cid, t, i, params, tool, placement, seed, self))
                groups.append(group)
        out = []
        for n in range(max((len(g) for g in groups), default=0)):
            out.extend(g[n] for g in groups if n < len(g))
        return out


# ------------------------------------------------------------------------------------------------ loading --
class _Checker:
    def __init__(self, path: Path, source: Source, pos: Positions) -> None:
        self.path, self.source, self.pos = path, source, pos
        self.errors: list[Diagnostic] = []
        self.broken: set[str] = set()  # families with an error (not reported again where they are used)

    def span(self, path: tuple, value: bool = False) -> Span:
        line, col = self.pos.value(path) if value else self.pos.key(path)
        return Span(self.source, line, col, line, col + 1)

    def error(self, path: tuple, message: str, value: bool = False) -> None:
        self.errors.append(Diagnostic(Severity.ERROR, self.span(path, value), message))

    def keys(self, table: dict, path: tuple, allowed, what: str) -> None:
        for key in table:
            if key not in allowed:
                self.error(path + (key,), f"unknown key '{key}' in {what}{did_you_mean(key, allowed)}")

    def number(self, v, path: tuple, *, integer: bool = False, positive: bool = True) -> float | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            self.error(path, f"expected {'an integer' if integer else 'a number'}, got {_show(v)}", value=True)
            return None
        if not math.isfinite(v) or (positive and v <= 0) or (not positive and v < 0):
            self.error(path, f"expected a {'positive' if positive else 'non-negative'} finite number, got {v}",
                       value=True)
            return None
        return v

    def values(self, v, path: tuple, *, integer: bool = False, positive: bool = True) -> list | None:
        """A range value (module docstring) as its list of values; None after an error."""
        if isinstance(v, dict):
            self.keys(v, path, ("min", "max", "steps"), "a range")
            if not {"min", "max"} <= set(v):
                self.error(path, "a range needs both 'min' and 'max'", value=True)
                return None
            lo = self.number(v["min"], path + ("min",), integer=integer, positive=positive)
            hi = self.number(v["max"], path + ("max",), integer=integer, positive=positive)
            steps = self.number(v.get("steps", 2 if v.get("min") != v.get("max") else 1), path + ("steps",),
                                integer=True)
            if lo is None or hi is None or steps is None:
                return None
            if lo > hi:
                self.error(path + ("min",), f"range min {lo} > max {hi}")
                return None
            vals = [lo] if steps == 1 else [float(x) for x in np.linspace(lo, hi, int(steps))]
            return [int(round(x)) for x in vals] if integer else [round(x, 6) for x in vals]
        if isinstance(v, list):
            if not v:
                self.error(path, "an empty list: no values", value=True)
                return None
            got = [self.number(x, path + (k,), integer=integer, positive=positive) for k, x in enumerate(v)]
            return None if any(g is None for g in got) else got
        got = self.number(v, path, integer=integer, positive=positive)
        return None if got is None else [got]

    def strings(self, v, path: tuple) -> list[str] | None:
        items = v if isinstance(v, list) else [v]
        if not items:
            self.error(path, "an empty list: no values", value=True)
            return None
        for k, x in enumerate(items):
            if not isinstance(x, str):
                self.error(path + (k,) if isinstance(v, list) else path, f"expected a string, got {_show(x)}",
                           value=True)
                return None
        return list(items)


def _show(v) -> str:
    return f"'{v}'" if isinstance(v, str) else type(v).__name__ if isinstance(v, (dict, list)) else repr(v)


def load_grid(path: str | Path) -> Grid:
    """Read and check a grid file; every fault found is raised at once as a DiagnosticError (exit 2)."""
    path = Path(path)
    source = Source.read(path)
    try:
        data = tomllib.loads(source.text)
    except tomllib.TOMLDecodeError as exc:
        line, col = _toml_position(str(exc))
        raise DiagnosticError([Diagnostic(Severity.ERROR, Span(source, line, col, line, col + 1),
                                          f"not valid TOML: {str(exc).split(' (at ')[0]}")]) from None
    ck = _Checker(path, source, locate(source.text))
    ck.keys(data, (), ("grid", "family", "template"), "the grid file")
    g = data.get("grid", {})
    if not isinstance(g, dict):
        ck.error(("grid",), "'grid' must be a table: [grid]")
        g = {}
    ck.keys(g, ("grid",), GRID_KEYS, "[grid]")
    opts = {k: g.get(k, d) for k, d in GRID_KEYS.items()}
    domain = None
    if "domain" not in g:
        ck.error(("grid",), "[grid] needs 'domain', the domain file the problems are planned in")
    elif not isinstance(g["domain"], str):
        ck.error(("grid", "domain"), f"expected a path, got {_show(g['domain'])}", value=True)
    else:
        domain = (path.parent / g["domain"]).resolve()
        if not domain.is_file():
            ck.error(("grid", "domain"), f"domain file '{g['domain']}' not found (looked for {domain})", value=True)
    seeds = ck.values(opts["seeds"], ("grid", "seeds"), integer=True, positive=False) or [0]
    k_pert = ck.number(opts["perturbations"], ("grid", "perturbations"), integer=True, positive=False)
    jp = ck.number(opts["jitter_position"], ("grid", "jitter_position"), positive=False)
    jy = ck.number(opts["jitter_yaw"], ("grid", "jitter_yaw"), positive=False)
    timeout = ck.number(opts["timeout"], ("grid", "timeout"))
    deadline = ck.number(opts["deadline"], ("grid", "deadline"))
    replans = ck.number(opts["replans"], ("grid", "replans"), integer=True, positive=False)
    if not isinstance(opts["forced"], bool):
        ck.error(("grid", "forced"), f"expected true or false, got {_show(opts['forced'])}", value=True)
    placements = ck.strings(opts["placements"], ("grid", "placements")) or ["table"]
    for k, p in enumerate(placements):
        if p not in tp.PLACEMENTS:
            ck.error(("grid", "placements", k) if isinstance(opts["placements"], list) else ("grid", "placements"),
                     f"unknown placement '{p}'; expected one of {', '.join(tp.PLACEMENTS)}", value=True)
    families = _families(ck, data.get("family", []), path.parent)
    templates = _templates(ck, data.get("template", []), families, placements)
    if ck.errors:
        raise DiagnosticError(ck.errors)
    return Grid(path, source, str(opts["name"]) or path.stem, domain, tuple(seeds), int(k_pert), float(jp), float(jy),
                float(timeout), float(deadline), int(replans), bool(opts["forced"]), tuple(placements), families,
                templates)


def _toml_position(message: str) -> tuple[int, int]:
    """tomllib's own position, which it gives only in its message: '... (at line L, column C)'."""
    try:
        tail = message.rsplit("(at line ", 1)[1]
        line, col = tail.rstrip(")").split(", column ")
        return int(line), int(col)
    except (IndexError, ValueError):
        return 1, 1


def _tables(ck: _Checker, items, name: str) -> list[dict]:
    if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
        ck.error((name,), f"'{name}' must be an array of tables: [[{name}]]")
        return []
    return items


def _families(ck: _Checker, items, base: Path) -> dict[str, Family]:
    out: dict[str, Family] = {}
    for i, fam in enumerate(_tables(ck, items, "family")):
        path = ("family", i)
        name, kind = fam.get("name"), fam.get("kind")
        if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum():
            ck.error(path + ("name",) if "name" in fam else path,
                     "a family needs a 'name' (letters, digits, '-' and '_')", value="name" in fam)
            continue
        if name in out:
            ck.error(path + ("name",), f"family '{name}' is defined twice", value=True)
            continue
        if not isinstance(kind, str) or kind not in KINDS:
            ck.error(path + ("kind",) if "kind" in fam else path,
                     f"family '{name}' needs a 'kind', one of {', '.join(KINDS)}", value="kind" in fam)
            continue
        spec = PARAMS[kind]
        ck.broken.add(name)  # until it is built
        ck.keys(fam, path, ("name", "kind", *spec), f"a {kind} family")
        axes: list[tuple[str, list]] = []
        ok = True
        for p, default in spec.items():
            if p not in fam and default is None:
                ck.error(path, f"a {kind} family needs '{p}'")
                ok = False
                continue
            raw = fam.get(p, default)
            if raw == []:
                ck.error(path + (p,), f"family '{name}' has no members: '{p}' is an empty list", value=True)
                ok = False
                continue
            if p in STRINGS:
                vals = ck.strings(raw, path + (p,))
            else:
                vals = ck.values(raw, path + (p,), integer=(p == "tines"), positive=(p != "bend"))
            if vals is None:
                ok = False
                continue
            lo_hi = LIMITS.get(p)
            for k, v in enumerate(vals):
                if lo_hi and not lo_hi[0] <= v <= lo_hi[1]:
                    ck.error(path + (p,), f"'{p}' must be within {lo_hi[0]}–{lo_hi[1]}, got {v}", value=True)
                    ok = False
                if p == "member" and v not in _thesis_members():
                    ck.error(path + (p,), f"unknown thesis object '{v}'; expected one of "
                                          f"{', '.join(_thesis_members())}", value=True)
                    ok = False
            axes.append((p, vals))
        if not ok:
            continue
        members = _members(ck, name, kind, axes, base, path)
        if members is not None and not members:
            ck.error(path, f"family '{name}' has no members")
        elif members is not None:
            out[name] = Family(name, kind, tuple(members))
            ck.broken.discard(name)
    return out


def _thesis_members() -> tuple[str, ...]:
    from affpddl.evaluate.tools import THESIS

    return tuple(THESIS)


def _members(ck: _Checker, name: str, kind: str, axes, base: Path, path: tuple) -> list[Tool] | None:
    if kind == "mesh":
        files: list[Path] = []
        for pattern in dict(axes)["glob"]:
            found = sorted(Path(f).resolve() for f in globbing.glob(str(base / pattern), recursive=True))
            if not found:
                ck.error(path + ("glob",), f"no mesh file matches '{pattern}' (looked in {base})", value=True)
                return None
            files.extend(found)
        out = []
        for k, (f, scale) in enumerate(itertools.product(dict.fromkeys(files), dict(axes)["scale"])):
            bounds = _mesh_bounds(f, scale)
            if bounds is None:
                ck.error(path + ("glob",), f"mesh file '{f.name}' cannot be read as a mesh", value=True)
                return None
            data = f.read_bytes() + f"scale={scale}".encode()
            out.append(make_tool(name, kind, k, {"file": str(f), "scale": scale}, mesh_bounds=bounds,
                                 mesh_digest=hashlib.sha256(data).hexdigest()))
        return out
    out = []
    for k, combo in enumerate(itertools.product(*(vals for _, vals in axes))):
        tool = make_tool(name, kind, k, dict(zip((p for p, _ in axes), combo)))
        if len(tool.parts) > MAX_PARTS:
            ck.error(path, f"a member of '{name}' has {len(tool.parts)} parts; at most {MAX_PARTS} are simulated")
            return None
        out.append(tool)
    return out


def _mesh_bounds(f: Path, scale: float):
    try:
        import trimesh

        mesh = trimesh.load(str(f), force="mesh")
        if mesh.vertices.size == 0:
            return None
        return mesh.bounds[0] * scale, mesh.bounds[1] * scale
    except Exception:  # any reader failure is the file's fault here
        return None


def _templates(ck: _Checker, items, families: dict[str, Family], placements) -> list[Template]:
    out: list[Template] = []
    names: set[str] = set()
    for i, t in enumerate(_tables(ck, items, "template")):
        path = ("template", i)
        name, kind = t.get("name"), t.get("kind")
        if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum() or name in names:
            ck.error(path + ("name",) if "name" in t else path,
                     "a template needs a unique 'name' (letters, digits, '-' and '_')", value="name" in t)
            continue
        names.add(name)
        if not isinstance(kind, str) or kind not in tp.TEMPLATES:
            ck.error(path + ("kind",) if "kind" in t else path,
                     f"template '{name}' needs a 'kind', one of {', '.join(tp.TEMPLATES)}", value="kind" in t)
            continue
        defaults = tp.TEMPLATES[kind]
        ck.keys(t, path, ("name", "kind", "families", *defaults), f"a {kind} template")
        fams = (ck.strings(t["families"], path + ("families",)) or []) if "families" in t else list(families)
        if not fams and not ck.broken:
            ck.error(path, f"template '{name}' has no family to run with: the grid has no [[family]]")
        for k, f in enumerate(fams):
            if f not in families and f not in ck.broken:
                ck.error(path + ("families", k) if isinstance(t.get("families"), list) else path + ("families",),
                         f"no family named '{f}'{did_you_mean(f, families)}", value=True)
        axes = []
        for p, d in defaults.items():
            signed = p in tp.SIGNED
            axes.append((p, ck.values(t.get(p, d), path + (p,), positive=p not in tp.NON_NEGATIVE) if not signed
                         else _signed(ck, t.get(p, d), path + (p,))))
        if any(v is None for _, v in axes):
            continue
        instances = [dict(zip((p for p, _ in axes), combo)) for combo in itertools.product(*(v for _, v in axes))]
        for inst in instances:
            lay = tp.layout(kind, inst)
            if tp.can_blocked(lay) is not None:
                at = ("can_y" if inst.get("can_y") and "can_y" in t else "can_offset" if kind == "push-slot" else
                      "cube_x" if kind == "pull-table" else "can_x")
                ck.error(path + (at,) if at in t else path,
                         f"template '{name}': the can starts inside an obstacle at "
                         f"{', '.join(f'{k}={v:g}' for k, v in inst.items())}")
                break
            bad = next(((f, tool, pl) for f in fams if f in families for tool in families[f].members
                        for pl in placements if tp.tool_blocked(tool, tp.place(tool, pl, lay.tool_y), lay) is not None),
                       None)
            if bad is not None:
                ck.error(path + ("tool_y",) if "tool_y" in t else path,
                         f"template '{name}': tool {bad[1].label} placed '{bad[2]}' at y = {lay.tool_y:g} enters an "
                         f"obstacle; choose another tool_y")
                break
        out.append(Template(name, kind, tuple(instances), tuple(f for f in fams if f in families),
                            ck.span(path)))
    if not out and not ck.errors:
        ck.errors.append(Diagnostic(Severity.ERROR, Span(ck.source, 1, 1, 1, 2), "the grid has no [[template]]"))
    return out


def _signed(ck: _Checker, v, path: tuple) -> list | None:
    """A range value that may be negative (a lateral offset)."""
    if isinstance(v, dict) and {"min", "max"} <= set(v):
        lo, hi, steps = v["min"], v["max"], v.get("steps", 2 if v["min"] != v["max"] else 1)
        for key, x in (("min", lo), ("max", hi)):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                ck.error(path + (key,), f"expected a number, got {_show(x)}", value=True)
                return None
        if lo > hi:
            ck.error(path + ("min",), f"range min {lo} > max {hi}")
            return None
        n = ck.number(steps, path + ("steps",), integer=True)
        return None if n is None else ([float(lo)] if n == 1 else [round(float(x), 6) for x in np.linspace(lo, hi, n)])
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return [float(v)]
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return [float(x) for x in v]
    ck.error(path, f"expected a number, a list of numbers or a range, got {_show(v)}", value=True)
    return None
