"""The problem's geometry: the `:scene` section read into checked values.

    (:scene
      (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
      (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
      (body can :shape (cylinder 0.033 0.122) :pose (1.28 0 0.811) :mass 0.3
            :properties ((rigidity true)))
      (region p1 :shape (box 0.2 0.2 0.1) :pose (1.7 0 0.8)))

Lengths are metres, angles radians.  A pose is (x y z), (x y z roll pitch yaw)
or (x y z qw qx qy qz).  A shape's pose places its centre: the centre of a box,
sphere, cylinder or capsule (whose axis is the local z axis), the origin of a
mesh file, the origin of a compound's frame (its parts are placed in it).  Every entry and value is checked here, with the
position of the offending datum; nothing geometric is computed yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from affpddl.diagnostics import DiagnosticError, Diagnostics, Span, did_you_mean
from affpddl.grammar import ast
from affpddl.model.registry import ROBOT_MODELS
from affpddl.model.urdf import scan_urdf


@dataclass(frozen=True, slots=True)
class Pose:
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # quaternion w x y z


@dataclass(frozen=True, slots=True)
class Box:
    size: tuple[float, float, float]  # full extents along x, y, z


@dataclass(frozen=True, slots=True)
class Cylinder:
    radius: float
    length: float  # along the local z axis


@dataclass(frozen=True, slots=True)
class Sphere:
    radius: float


@dataclass(frozen=True, slots=True)
class Capsule:
    radius: float
    length: float  # of the cylindrical part, along local z


@dataclass(frozen=True, slots=True)
class Mesh:
    path: str  # resolved against the problem file's folder
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True, slots=True)
class Part:
    shape: "Shape"
    pose: Pose


@dataclass(frozen=True, slots=True)
class Compound:
    parts: tuple[Part, ...]


Shape = Union[Box, Cylinder, Sphere, Capsule, Mesh, Compound]


@dataclass(frozen=True, slots=True)
class Body:
    """A movable object of the problem with its geometry."""

    name: str
    shape: Shape
    pose: Pose
    mass: float | None = None
    properties: tuple[tuple[str, Union[str, float]], ...] = ()
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Obstacle:
    """Fixed geometry of the environment (a table, a wall); not a problem object."""

    name: str
    shape: Shape
    pose: Pose
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Region:
    """A goal region or named pose: where an object's position may lie."""

    name: str
    shape: Shape
    pose: Pose
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Robot:
    name: str
    model: str | None  # a built-in model name, or None with a URDF
    urdf: str | None
    base: Pose
    joints: tuple[tuple[str, float], ...]  # joints held fixed at a value (torso height)
    arm: tuple[str, ...] = ()  # the arm chain, for a URDF
    end_effector: str | None = None  # the last link, for a URDF
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Scene:
    robot: Robot | None
    bodies: dict[str, Body]
    obstacles: dict[str, Obstacle]
    regions: dict[str, Region]


class _Bad(Exception):
    """A datum that is wrong; the message is already reported."""


ENTRY_KEYS = {
    "robot": (":model", ":urdf", ":base", ":joints", ":arm", ":end-effector"),
    "body": (":shape", ":pose", ":mass", ":properties"),
    "obstacle": (":shape", ":pose"),
    "region": (":shape", ":pose"),
}
SHAPES = {"box": 3, "cylinder": 2, "sphere": 1, "capsule": 2, "mesh": None, "compound": None}


class SceneReader:
    def __init__(self, problem: ast.Problem, domain, objects: dict[str, tuple[str, ...]], d: Diagnostics) -> None:
        self.problem = problem
        self.domain = domain
        self.objects = {name.lower(): name for name in objects}
        self.d = d
        self.folder = Path(problem.source.name).parent
        self.named: set[str] = set()  # every entry's name, valid or not

    def fail(self, span: Span, message: str):
        self.d.error(span, message)
        raise _Bad()

    # ---------------------------------------------------------------- read --
    def read(self, data: tuple[ast.Datum, ...]) -> Scene:
        robot = None
        bodies: dict[str, Body] = {}
        obstacles: dict[str, Obstacle] = {}
        regions: dict[str, Region] = {}
        seen: dict[str, Span] = {}
        for entry in data:
            # The name is taken before the entry is checked: an entry whose kind
            # or attribute is wrong still names its object.
            if isinstance(entry, ast.DatumList) and len(entry.items) > 1 and isinstance(entry.items[1], ast.Ident):
                self.named.add(entry.items[1].text)
            try:
                kind, name, attrs = self.entry(entry)
                key = name.text.lower()
                if key in seen:
                    first = seen[key]
                    self.fail(name.span, f"'{name.text}' is in the scene twice (first at {first.line}:{first.column})")
                seen[key] = name.span
                if kind == "robot":
                    if robot is not None:
                        self.fail(name.span, "the scene has a second robot; affpddl plans for one")
                    robot = self.robot(self.object_name(name, "robot"), attrs, entry.span)
                elif kind == "body":
                    body = self.body(self.object_name(name, "body"), attrs, entry.span)
                    bodies[body.name] = body
                elif kind == "obstacle":
                    if key in self.objects:
                        self.fail(name.span, f"obstacle '{name.text}' has the name of a problem object; an object with geometry is a (body ...)")
                    shape, pose = self.placed(attrs, entry.span, name.text)
                    obstacles[name.text] = Obstacle(name.text, shape, pose, entry.span)
                else:
                    region_name = self.object_name(name, "region")
                    shape, pose = self.placed(attrs, entry.span, name.text)
                    regions[region_name] = Region(region_name, shape, pose, entry.span)
            except _Bad:
                continue
        return Scene(robot, bodies, obstacles, regions)

    def entry(self, datum: ast.Datum):
        if not isinstance(datum, ast.DatumList) or not datum.items:
            self.fail(_span(datum), "expected a scene entry such as (body NAME :shape ... :pose ...)")
        head = datum.items[0]
        kinds = tuple(ENTRY_KEYS)
        if not isinstance(head, ast.Ident) or head.key not in ENTRY_KEYS:
            text = _text(head)
            self.fail(_span(head), f"unknown scene entry '{text}'{did_you_mean(text, kinds) or '; expected one of ' + ', '.join(kinds)}")
        if len(datum.items) < 2 or not isinstance(datum.items[1], ast.Ident) or datum.items[1].is_variable \
                or datum.items[1].text.startswith(":"):
            at = datum.items[1] if len(datum.items) > 1 else datum
            self.fail(_span(at), f"expected the name of the {head.key} after '{head.text}'")
        attrs = self.attributes(head.key, datum.items[2:], datum)
        return head.key, datum.items[1], attrs

    def attributes(self, kind: str, items: tuple[ast.Datum, ...], entry: ast.DatumList) -> dict[str, tuple[ast.Ident, ast.Datum]]:
        allowed = ENTRY_KEYS[kind]
        out: dict[str, tuple[ast.Ident, ast.Datum]] = {}
        i = 0
        while i < len(items):
            key = items[i]
            if not isinstance(key, ast.Ident) or not key.text.startswith(":"):
                self.fail(_span(key), f"expected a :keyword in the {kind} entry, found '{_text(key)}'")
            if key.key not in allowed:
                hint = did_you_mean(key.text, allowed)
                self.fail(key.span, f"unknown {kind} attribute '{key.text}'{hint or '; expected one of ' + ', '.join(allowed)}")
            if key.key in out:
                self.fail(key.span, f"{key.text} is given twice")
            if i + 1 >= len(items) or (isinstance(items[i + 1], ast.Ident) and items[i + 1].text.startswith(":")):
                self.fail(key.span, f"{key.text} needs a value")
            out[key.key] = (key, items[i + 1])
            i += 2
        return out

    def object_name(self, name: ast.Ident, kind: str) -> str:
        declared = self.objects.get(name.key)
        if declared is None:
            hint = did_you_mean(name.text, self.objects.values())
            self.fail(name.span, f"scene {kind} '{name.text}' is not an object of the problem{hint}")
        return declared

    # ------------------------------------------------------------- entries --
    def robot(self, name: str, attrs, span: Span) -> Robot:
        model = urdf = None
        if ":model" in attrs and ":urdf" in attrs:
            self.fail(attrs[":urdf"][0].span, "give the robot either :model or :urdf, not both")
        if ":model" in attrs:
            key, value = attrs[":model"]
            model = self.word(value, "a robot model name").lower()
            if model not in ROBOT_MODELS:
                known = ", ".join(ROBOT_MODELS)
                self.fail(_span(value), f"unknown robot model '{model}'{did_you_mean(model, ROBOT_MODELS) or '; built in: ' + known}")
            for only_urdf in (":arm", ":end-effector"):
                if only_urdf in attrs:
                    self.fail(attrs[only_urdf][0].span, f"{only_urdf} belongs with :urdf; the built-in model {model} knows its own")
        elif ":urdf" in attrs:
            urdf = self.file(attrs[":urdf"][1], "URDF file")
            self.safe_urdf(urdf)
            for needed in (":arm", ":end-effector"):
                if needed not in attrs:
                    self.fail(span, f"a robot given by :urdf needs {needed}")
        else:
            self.fail(span, f"robot '{name}' needs :model (built in: {', '.join(ROBOT_MODELS)}) or :urdf")
        base = self.pose(attrs[":base"][1]) if ":base" in attrs else Pose()
        joints: list[tuple[str, float]] = []
        if ":joints" in attrs:
            for item in self.list_of(attrs[":joints"][1], "a list of (joint value) pairs"):
                pair = self.list_of(item, "(joint value)")
                if len(pair) != 2:
                    self.fail(_span(item), "expected (joint value)")
                joints.append((self.word(pair[0], "a joint name"), self.number(pair[1])))
        arm = tuple(self.word(j, "a joint name") for j in self.list_of(attrs[":arm"][1], "a list of joint names")) if ":arm" in attrs else ()
        ee = self.word(attrs[":end-effector"][1], "a link name") if ":end-effector" in attrs else None
        return Robot(name, model, urdf, base, tuple(joints), arm, ee, span)

    def body(self, name: str, attrs, span: Span) -> Body:
        shape, pose = self.placed(attrs, span, name)
        mass = None
        if ":mass" in attrs:
            mass = self.number(attrs[":mass"][1])
            if mass <= 0:
                self.fail(_span(attrs[":mass"][1]), f"the mass of '{name}' must be positive")
        props: list[tuple[str, Union[str, float]]] = []
        if ":properties" in attrs:
            for item in self.list_of(attrs[":properties"][1], "a list of (property value) pairs"):
                pair = self.list_of(item, "(property value)")
                if len(pair) != 2:
                    self.fail(_span(item), "expected (property value)")
                prop_name = self.word(pair[0], "a property name")
                prop = self.domain.properties.get(prop_name.lower())
                if prop is None:
                    hint = did_you_mean(prop_name, (p.name for p in self.domain.properties.values()))
                    self.fail(_span(pair[0]), f"undeclared property '{prop_name}'{hint}")
                if prop.dynamic:
                    self.fail(_span(pair[0]), f"'{prop.name}' is a :dynamic property; a body is given static properties only")
                value = pair[1]
                if isinstance(value, ast.Number):
                    props.append((prop.name, self.number(value)))
                elif isinstance(value, (ast.Ident, ast.String)) and not _text(value).startswith((":", "?")):
                    props.append((prop.name, _text(value)))
                else:
                    self.fail(_span(value), "a property value is a name, a number or a string")
        return Body(name, shape, pose, mass, tuple(props), span)

    def placed(self, attrs, span: Span, name: str) -> tuple[Shape, Pose]:
        if ":shape" not in attrs:
            self.fail(span, f"'{name}' needs a :shape")
        shape = self.shape(attrs[":shape"][1])
        pose = self.pose(attrs[":pose"][1]) if ":pose" in attrs else Pose()
        return shape, pose

    # -------------------------------------------------------------- values --
    def shape(self, datum: ast.Datum) -> Shape:
        items = self.list_of(datum, "a shape such as (box X Y Z)")
        if not items or not isinstance(items[0], ast.Ident) or items[0].key not in SHAPES:
            text = _text(items[0]) if items else "()"
            self.fail(_span(items[0] if items else datum),
                      f"unknown shape '{text}'{did_you_mean(text, SHAPES) or '; expected one of ' + ', '.join(SHAPES)}")
        kind = items[0].key
        args = items[1:]
        if kind == "mesh":
            if not args:
                self.fail(_span(datum), "expected (mesh \"FILE\" [:scale S])")
            path = self.file(args[0], "mesh file")
            scale = (1.0, 1.0, 1.0)
            rest = args[1:]
            if rest:
                if len(rest) != 2 or not (isinstance(rest[0], ast.Ident) and rest[0].key == ":scale"):
                    self.fail(_span(rest[0]), "expected :scale S or :scale (SX SY SZ) after the mesh file")
                if isinstance(rest[1], ast.DatumList):
                    scale = self.numbers(rest[1], (3,), "a scale (SX SY SZ)")
                else:
                    s = self.number(rest[1])
                    scale = (s, s, s)
                if min(scale) <= 0:
                    self.fail(_span(rest[1]), "a mesh scale must be positive")
            return Mesh(path, scale)
        if kind == "compound":
            if not args:
                self.fail(_span(datum), "a compound needs at least one (part SHAPE :pose POSE)")
            return Compound(tuple(self.part(a) for a in args))
        n = SHAPES[kind]
        if len(args) != n:
            self.fail(_span(datum), f"a {kind} takes {n} size{'s' if n > 1 else ''}, but {len(args)} {'is' if len(args) == 1 else 'are'} given")
        sizes = tuple(self.number(a) for a in args)
        for a, v in zip(args, sizes):
            if v <= 0:
                self.fail(_span(a), f"a {kind}'s sizes must be positive, not {_text(a)}")
        if kind == "box":
            return Box(sizes)  # type: ignore[arg-type]
        if kind == "sphere":
            return Sphere(sizes[0])
        return (Cylinder if kind == "cylinder" else Capsule)(sizes[0], sizes[1])

    def part(self, datum: ast.Datum) -> Part:
        items = self.list_of(datum, "(part SHAPE :pose POSE)")
        if not items or not isinstance(items[0], ast.Ident) or items[0].key != "part" or len(items) not in (2, 4):
            self.fail(_span(datum), "expected (part SHAPE :pose POSE)")
        shape = self.shape(items[1])
        pose = Pose()
        if len(items) == 4:
            if not (isinstance(items[2], ast.Ident) and items[2].key == ":pose"):
                self.fail(_span(items[2]), "expected :pose after the part's shape")
            pose = self.pose(items[3])
        return Part(shape, pose)

    def pose(self, datum: ast.Datum) -> Pose:
        values = self.numbers(datum, (3, 6, 7), "a pose (X Y Z), (X Y Z ROLL PITCH YAW) or (X Y Z QW QX QY QZ)")
        position = values[:3]
        if len(values) == 3:
            return Pose(position)  # type: ignore[arg-type]
        if len(values) == 6:
            return Pose(position, _quaternion_from_rpy(*values[3:]))  # type: ignore[arg-type]
        q = values[3:]
        norm = math.sqrt(sum(c * c for c in q))
        if norm < 1e-9:
            self.fail(_span(datum), "the quaternion of a pose must not be zero")
        return Pose(position, tuple(c / norm for c in q))  # type: ignore[arg-type]

    def numbers(self, datum: ast.Datum, counts: tuple[int, ...], what: str) -> tuple[float, ...]:
        items = self.list_of(datum, what)
        if len(items) not in counts:
            wanted = " or ".join(map(str, counts)) if len(counts) < 3 else ", ".join(map(str, counts[:-1])) + f" or {counts[-1]}"
            self.fail(_span(datum), f"expected {what}, with {wanted} numbers, not {len(items)}")
        return tuple(self.number(i) for i in items)

    def number(self, datum: ast.Datum) -> float:
        if not isinstance(datum, ast.Number):
            self.fail(_span(datum), f"expected a number, found '{_text(datum)}'")
        if not math.isfinite(datum.value):
            self.fail(datum.span, f"'{datum.text}' is not a finite number")
        return datum.value

    def word(self, datum: ast.Datum, what: str) -> str:
        if not isinstance(datum, ast.Ident) or datum.text.startswith((":", "?")):
            self.fail(_span(datum), f"expected {what}, found '{_text(datum)}'")
        return datum.text

    def list_of(self, datum: ast.Datum, what: str) -> tuple[ast.Datum, ...]:
        if not isinstance(datum, ast.DatumList):
            self.fail(_span(datum), f"expected {what}, found '{_text(datum)}'")
        return datum.items

    def safe_urdf(self, path: str) -> None:
        """A URDF with a DTD or entity declarations is refused here, before any parser reads it."""
        try:
            scan_urdf(path)
        except DiagnosticError as exc:
            self.d.extend(exc.diagnostics)
            raise _Bad() from None

    def file(self, datum: ast.Datum, what: str) -> str:
        if not isinstance(datum, ast.String):
            self.fail(_span(datum), f"expected the {what} as a \"quoted path\"")
        path = Path(datum.value)
        if not path.is_absolute():
            path = self.folder / path
        if not path.is_file():
            self.fail(datum.span, f"{what} '{datum.value}' not found (looked for {path})")
        return str(path)


def _span(datum: ast.Datum) -> Span:
    return datum.span


def _text(datum: ast.Datum) -> str:
    if isinstance(datum, ast.Ident):
        return datum.text
    if isinstance(datum, ast.Number):
        return datum.text
    if isinstance(datum, ast.String):
        return f'"{datum.value}"'
    return "(...)"


def _quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Fixed-axis x-y-z (URDF) roll, pitch, yaw as a unit quaternion (w, x, y, z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def compile_scene(problem: ast.Problem, domain, objects: dict[str, tuple[str, ...]], d: Diagnostics) -> tuple[Scene, set[str]]:
    """The scene, and the names of all its entries (those with errors too, so
    that no follow-on 'needs geometry' error is reported for them)."""
    reader = SceneReader(problem, domain, objects, d)
    scene = reader.read(problem.scene or ())
    return scene, {reader.objects.get(n.lower(), n) for n in reader.named}
