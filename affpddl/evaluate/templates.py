"""Task templates of an evaluation grid: the project's four scene layouts, generalised by parameters.

Each template is one of the bundled problems with its dimensions made parameters (metres; the defaults are
the bundled scene's).  Every scene has the Fetch at the origin facing +x with its torso at 0.2 m, the table
1.2 × 1.2 × 0.75 m centred at x = 1.0, the can (Ø0.066 × 0.122 m, 0.3 kg) standing on it, and one tool
placed by the grid's placement policy at y = `tool_y` (`place`).

| kind | from | parameters | goal |
| --- | --- | --- | --- |
| push-slot | push-screwdriver | slot_width 0.05, slot_height 0.25, barrier_x 0.92, channel_width 0.10, channel_length 0.165, can_offset 0.13 (behind the barrier), can_y 0, tool_y -0.40 | the can in a region just beyond the channel |
| pull-channel | pull-skillet | channel_width 0.32, wall_length 0.40, wall_x 1.05, wall_height 0.06, can_x 0.92, can_y 0, region_x 0.72, tool_y -0.40 | the can in a region nearer the robot |
| pick-via-pull | pick-hammer | channel_width 0.09, wall_length 0.35, wall_x 0.975, wall_height 0.06, can_x 0.90, can_y 0, tool_y 0.40 | the can held |
| pull-then-push | pull-then-push | channel_width 0.09, wall_length 0.35, wall_x 0.975, wall_height 0.06, can_x 0.90, can_y 0, region_x 0.95, region_y 0.30, tool_y -0.40 | the can in a region behind the channel's wall (a dead end) |
| pull-table | ManiSkill3's PullCubeTool-v1 | cube 0.04, cube_x 0.90, cube_y 0.05, region_x 0.72, tool_y -0.25, spread 0.03, draw 0 | a small cube (edge `cube`, 0.1 kg) lying on the bare table top beyond the bare gripper's reach, pulled into a region nearer the robot |

pull-table has no walls: the object is a cube of edge `cube` instead of the can, its centre `cube / 2` above the
table top, and the region (0.12 m cube) at `region_x` on the cube's line toward the robot. `draw` >= 1
randomises the layout as PullCubeTool does: the cube's x and y and the tool's y each moved by a uniform draw in
±`spread` from a generator seeded by the draw's number (the region follows the cube's y); draw 0 keeps the
parameters as given. The tool that suits it is an L of two boxes (PullCubeTool's: an `l-hook` with shaft 0.20,
arm 0.075, width and thickness 0.05).

Placement policies: `table` (lying on the table, its near end 0.04 m from the table's edge), `stand` (on a
box 0.16 × 0.20 × 0.08 m whose near edge is 0.05 m behind the tool's near end: that end overhangs toward
the robot; moved back, and aside, for a tool whose centre of mass would lie beyond it or less than 0.03 m
inside its edges, which would tip off it at the start), `turned` (as `table`, turned 180° about the vertical).

`modes` says which strokes the task is expected to need (push, pull): used only to report which of the
planner's judgements of the tool answers the cell, never given to the planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affpddl.evaluate.tools import Tool, footprint, rpy_matrix

TABLE_TOP = 0.75
CAN_RADIUS, CAN_HEIGHT = 0.033, 0.122
CAN_Z = 0.811
NEAR_X = 0.44  # m: where a placed tool's near end lies
STAND = (0.16, 0.20, 0.08)
STAND_BEHIND = 0.05  # m: the stand's near edge behind the tool's near end (that end overhangs toward the robot)
STAND_MARGIN = 0.03  # m: the tool's centre of mass at least this far inside the stand's edges
PLACEMENTS = ("table", "stand", "turned")

TEMPLATES: dict[str, dict[str, float]] = {
    "push-slot": {"slot_width": 0.05, "slot_height": 0.25, "barrier_x": 0.92, "channel_width": 0.10,
                  "channel_length": 0.165, "can_offset": 0.13, "can_y": 0.0, "tool_y": -0.40},
    "pull-channel": {"channel_width": 0.32, "wall_length": 0.40, "wall_x": 1.05, "wall_height": 0.06,
                     "can_x": 0.92, "can_y": 0.0, "region_x": 0.72, "tool_y": -0.40},
    "pick-via-pull": {"channel_width": 0.09, "wall_length": 0.35, "wall_x": 0.975, "wall_height": 0.06,
                      "can_x": 0.90, "can_y": 0.0, "tool_y": 0.40},
    "pull-then-push": {"channel_width": 0.09, "wall_length": 0.35, "wall_x": 0.975, "wall_height": 0.06,
                       "can_x": 0.90, "can_y": 0.0, "region_x": 0.95, "region_y": 0.30, "tool_y": -0.40},
    "pull-table": {"cube": 0.04, "cube_x": 0.90, "cube_y": 0.05, "region_x": 0.72, "tool_y": -0.25,
                   "spread": 0.03, "draw": 0.0},
}
MODES = {"push-slot": ("push",), "pull-channel": ("pull",), "pick-via-pull": ("pull",),
         "pull-then-push": ("pull", "push"), "pull-table": ("pull",)}
SIGNED = ("can_y", "tool_y", "region_y", "cube_y")  # parameters that may be negative
NON_NEGATIVE = ("spread", "draw")  # and those that may be 0
CUBE_MASS = 0.1


@dataclass(frozen=True)
class Box:
    dims: tuple[float, float, float]
    xyz: tuple[float, float, float]

    def overlaps(self, lo, hi, z0: float, z1: float, radius: float = 0.0) -> bool:
        """Does the footprint [lo, hi] (a rectangle; with `radius`, the disc of that radius about lo == hi)
        between heights z0..z1 enter this box?  Touching is not entering."""
        h = np.asarray(self.dims) / 2.0
        c = np.asarray(self.xyz)
        if z1 <= c[2] - h[2] + 1e-6 or z0 >= c[2] + h[2] - 1e-6:
            return False
        b_lo, b_hi = c[:2] - h[:2], c[:2] + h[:2]
        if radius > 0:
            nearest = np.clip(np.asarray(lo, float), b_lo, b_hi)
            return float(np.linalg.norm(nearest - np.asarray(lo, float))) < radius - 1e-6
        return bool(np.all(np.asarray(lo) < b_hi - 1e-6) and np.all(np.asarray(hi) > b_lo + 1e-6))


@dataclass
class Layout:
    """A template instance before names: its obstacles, the can, the regions, the goal."""

    obstacles: list[Box]
    can: tuple[float, float]
    regions: list[Box] = field(default_factory=list)
    goal: str = "at"  # "at" (the can in the first region) or "held"
    tool_y: float = 0.0
    cube: float = 0.0  # > 0: the object is a cube of this edge lying on the table top, not the can

    @property
    def body_z(self) -> float:
        """The object's centre height."""
        return TABLE_TOP + self.cube / 2 if self.cube else CAN_Z


def layout(kind: str, p: dict[str, float]) -> Layout:
    """The obstacles, can and regions of a template instance with parameters `p` (defaults filled in)."""
    table = Box((1.2, 1.2, TABLE_TOP), (1.0, 0.0, TABLE_TOP / 2))
    if kind == "push-slot":
        bx, w, h = p["barrier_x"], p["slot_width"], p["slot_height"]
        cw, L = p["channel_width"], p["channel_length"]
        boards = [Box((0.01, 0.225, h), (bx, s * (w / 2 + 0.1125), TABLE_TOP + h / 2)) for s in (1, -1)]
        walls = [Box((L, 0.01, 0.10), (bx + 0.005 + L / 2, s * (cw / 2 + 0.005), 0.80)) for s in (1, -1)]
        region = Box((0.08, 0.10, 0.12), (bx + 0.005 + L + 0.05, 0.0, CAN_Z))
        return Layout([table, *boards, *walls], (bx + p["can_offset"], p["can_y"]), [region], "at", p["tool_y"])
    if kind == "pull-table":
        x, y, ty = p["cube_x"], p["cube_y"], p["tool_y"]
        if p["draw"] >= 1:
            rng = np.random.default_rng(int(round(p["draw"])))
            dx, dy, dt = rng.uniform(-p["spread"], p["spread"], 3)
            x, y, ty = x + dx, y + dy, ty + dt
        c = p["cube"]
        region = Box((0.12, 0.12, 0.12), (p["region_x"], y, TABLE_TOP + c / 2))
        return Layout([table], (x, y), [region], "at", ty, c)
    cw, L, wx, wh = p["channel_width"], p["wall_length"], p["wall_x"], p["wall_height"]
    walls = [Box((L, 0.01, wh), (wx, s * (cw / 2 + 0.005), TABLE_TOP + wh / 2)) for s in (1, -1)]
    can = (p["can_x"], p["can_y"])
    if kind == "pull-channel":
        return Layout([table, *walls], can, [Box((0.12, 0.12, 0.12), (p["region_x"], 0.0, CAN_Z))], "at", p["tool_y"])
    if kind == "pick-via-pull":
        return Layout([table, *walls], can, [], "held", p["tool_y"])
    if kind == "pull-then-push":
        end = Box((0.01, cw + 0.02, wh), (wx + L / 2 - 0.005, 0.0, TABLE_TOP + wh / 2))
        region = Box((0.12, 0.12, 0.12), (p["region_x"], p["region_y"], CAN_Z))
        return Layout([table, *walls, end], can, [region], "at", p["tool_y"])
    raise ValueError(f"unknown template kind {kind!r}")


def can_blocked(lay: Layout) -> int | None:
    """The index of an obstacle the can starts inside, or None."""
    for k, box in enumerate(lay.obstacles):
        if lay.cube:  # its footprint (a square of the cube's edge, any yaw: the circle about it)
            if box.overlaps(lay.can, lay.can, TABLE_TOP, TABLE_TOP + lay.cube, radius=lay.cube / math.sqrt(2)):
                return k
        elif box.overlaps(lay.can, lay.can, TABLE_TOP, TABLE_TOP + CAN_HEIGHT, radius=CAN_RADIUS):
            return k
    return None


@dataclass(frozen=True)
class Placed:
    """A tool placed in a scene: its pose (x y z yaw) and the stand it lies on, if any."""

    x: float
    y: float
    z: float
    yaw: float
    stand: Box | None


def place(tool: Tool, policy: str, y: float) -> Placed:
    """Where the placement `policy` puts `tool` with its footprint centred on y (see the module's docstring)."""
    yaw = tool.base_yaw + (math.pi if policy == "turned" else 0.0)
    lo, hi, low = footprint(tool, yaw)
    x = NEAR_X - float(lo[0])
    cy = y - 0.5 * float(lo[1] + hi[1])
    top = TABLE_TOP
    stand = None
    if policy == "stand":
        sx, sy, sz = STAND
        com = np.array([x, cy]) + rpy_matrix(0.0, 0.0, yaw)[:2, :2] @ centre_of_mass(tool)[:2]
        # the near edge STAND_BEHIND behind the near end, moved back (and aside) as far as it takes to have
        # the tool's centre of mass STAND_MARGIN inside the stand: else the tool tips off it when let go
        near = max(NEAR_X + STAND_BEHIND, float(com[0]) + STAND_MARGIN - sx)
        side = float(np.clip(y, com[1] + STAND_MARGIN - sy / 2, com[1] - STAND_MARGIN + sy / 2))
        stand = Box(STAND, (near + sx / 2, side, TABLE_TOP + sz / 2))
        top = TABLE_TOP + sz
    return Placed(x, cy, top - low + 0.001, yaw, stand)


def centre_of_mass(tool: Tool) -> np.ndarray:
    """The tool's centre of mass in its frame at uniform density (its parts' centroids weighted by their
    volumes; a mesh tool: the centre of its bounds)."""
    if not tool.parts:
        return (np.asarray(tool.lo, dtype=float) + np.asarray(tool.hi, dtype=float)) / 2.0
    volumes = [float(np.prod(q.dims)) if q.kind == "box" else math.pi * q.dims[0] ** 2 * q.dims[1]
               for q in tool.parts]
    return sum(v * np.asarray(q.xyz, dtype=float) for v, q in zip(volumes, tool.parts)) / sum(volumes)


def tool_blocked(tool: Tool, where: Placed, lay: Layout) -> int | None:
    """The index of an obstacle of the layout that the placed tool's bounding box enters, or None."""
    lo, hi, low = footprint(tool, where.yaw)
    lo = np.asarray(lo) + (where.x, where.y)
    hi = np.asarray(hi) + (where.x, where.y)
    z0 = where.z + low
    z1 = z0 + (tool.hi[2] - tool.lo[2])
    for k, box in enumerate(lay.obstacles[1:], start=1):  # it lies on the table
        if box.overlaps(lo, hi, z0, z1):
            return k
    return None
