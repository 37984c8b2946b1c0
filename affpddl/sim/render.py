"""Pictures of a SimWorld: PyBullet's TinyRenderer (software, no GPU, no display) and Pillow.

    from affpddl.sim.render import render_png, Point, Segment, Box, Label, GifRecorder
    render_png(sim, "scene.png", overlays=[Point(can_centre, "red"), Label(can_centre, "can")])
    with GifRecorder(sim, "push.gif"):
        sim.move_linear(model, q, goal)

Overlays are 3D primitives drawn over the image after projecting them with the very view and projection matrices
the renderer used (so a point lands on the pixel of the surface it names); they are not occluded by the scene.
Colours are anything Pillow understands ("red", "#ff0000", (255, 0, 0)) or an RGB(A) tuple of floats in 0..1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence, Union

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from affpddl.sim.physics import pb, pose_matrix, quiet
from affpddl.sim.world import SimWorld

Colour = Union[str, Sequence[float], Sequence[int]]

FONT_PATHS = ("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "DejaVuSans.ttf")


# ---------------------------------------------------------------------------------------------------- camera --
@dataclass(frozen=True)
class Camera:
    """A pinhole camera at `eye` looking at `target` (z up), `fov` the vertical field of view in degrees."""

    eye: tuple[float, float, float] = (2.45, 1.55, 1.75)
    target: tuple[float, float, float] = (0.75, 0.0, 0.70)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    width: int = 640
    height: int = 480
    fov: float = 40.0
    near: float = 0.05
    far: float = 20.0

    def view_matrix(self) -> list[float]:
        return list(pb.computeViewMatrix(list(self.eye), list(self.target), list(self.up)))

    def projection_matrix(self) -> list[float]:
        return list(pb.computeProjectionMatrixFOV(self.fov, self.width / self.height, self.near, self.far))

    def sized(self, width: int, height: int) -> "Camera":
        return replace(self, width=int(width), height=int(height))

    def project(self, points) -> np.ndarray:
        """Pixel coordinates (u right, v down; column 2 is the clip w, <= 0 behind the camera) of 3D points."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        V = np.array(self.view_matrix()).reshape(4, 4).T  # PyBullet matrices are column-major
        Pr = np.array(self.projection_matrix()).reshape(4, 4).T
        clip = (Pr @ V @ np.c_[P, np.ones(len(P))].T).T
        w = clip[:, 3]
        safe = np.where(np.abs(w) < 1e-12, 1e-12, w)
        u = (clip[:, 0] / safe + 1) / 2 * self.width
        v = (1 - clip[:, 1] / safe) / 2 * self.height
        return np.c_[u, v, w]


def bounding_boxes(sim: SimWorld, names) -> list[tuple[np.ndarray, np.ndarray]]:
    """The world bounding boxes of every link of the named bodies and obstacles."""
    named = {**sim.obstacles, **sim.bodies}
    return [tuple(np.asarray(v, dtype=float) for v in pb.getAABB(named[n], link, physicsClientId=sim.client))
            for n in names if n in named for link in sim.links_of(n)]


def default_camera(sim: SimWorld, width: int = 640, height: int = 480, *,
                   direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0) -> Camera:
    """A camera from the front-left above (the robot faces +x; its left is +y; elevation ≈ 42°) that frames the
    robot, the obstacles and the bodies: the corners of their bounding boxes, cut 0.1 m below the lowest body (a
    table's legs are not of interest), fit in the image."""
    c = sim.client
    boxes = bounding_boxes(sim, [*sim.obstacles, *sim.bodies])
    if sim.robot is not None:
        n = pb.getNumJoints(sim.robot, physicsClientId=c)
        boxes += [tuple(np.asarray(v) for v in pb.getAABB(sim.robot, j, physicsClientId=c)) for j in range(-1, n)]
    if not boxes:
        return Camera(width=width, height=height, fov=fov)
    floor = None
    if sim.bodies:
        floor = min(a[2] for a, _ in bounding_boxes(sim, sim.bodies)) - 0.1
    return fit_camera(boxes, width, height, direction=direction, fov=fov, floor=floor)


def task_camera(sim: SimWorld, focus: Sequence[str], width: int = 640, height: int = 480, *,
                direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0, reach: float = 0.15,
                regions: Sequence[tuple[np.ndarray, np.ndarray]] = ()) -> Camera:
    """A camera framed on the task: the bounding boxes of the `focus` bodies (the goal's objects, the tools)
    and of `regions` (lo, hi corners), with every obstacle whose box comes within `reach` of theirs (a
    barrier, a channel's walls) -- but not one larger than 0.8 m (a table: only its top under the task,
    which the framing includes down to 0.05 m below the lowest focus body).  The robot is not framed."""
    boxes = bounding_boxes(sim, focus) + [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in regions]
    if not boxes:
        return default_camera(sim, width, height, direction=direction, fov=fov)
    lo = np.min([b[0] for b in boxes], axis=0) - reach
    hi = np.max([b[1] for b in boxes], axis=0) + reach
    for name in sim.obstacles:
        for a, b in bounding_boxes(sim, [name]):
            if np.all(b >= lo) and np.all(a <= hi) and np.max(b - a) <= 0.8:
                boxes.append((a, b))
    floor = min(a[2] for a, _ in boxes) - 0.05
    return fit_camera(boxes, width, height, direction=direction, fov=fov, floor=floor)


def fit_camera(boxes: Sequence[tuple[np.ndarray, np.ndarray]], width: int, height: int, *,
               direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0, floor: float | None = None,
               margin: float = 0.05, up: Sequence[float] = (0.0, 0.0, 1.0)) -> Camera:
    """The camera looking along -`direction` at which the corners of `boxes` (cut at z = `floor`) fill the
    image within a `margin` (a fraction of its size) and are centred in it."""
    lo = np.min([np.asarray(a, float) for a, _ in boxes], axis=0)
    hi = np.max([np.asarray(b, float) for _, b in boxes], axis=0)
    if floor is not None:
        lo[2] = max(lo[2], floor)
    centre = (lo + hi) / 2
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    cam = Camera((0.0, 0.0, 0.0), tuple(float(v) for v in centre), tuple(float(v) for v in up), width=width,
                 height=height, fov=fov)
    corners = np.array([[x, y, max(z, lo[2])] for a, b in boxes for x in (a[0], b[0]) for y in (a[1], b[1])
                        for z in (a[2], b[2])])
    # The distance at which every corner of every bounding box is inside the image with the margin
    # (bisection), then the camera shifted sideways so that the corners' picture is centred; three rounds.
    target = centre.copy()
    for _ in range(3):
        near, far = 0.1, 50.0
        for _ in range(40):
            mid = (near + far) / 2
            test = replace(cam, eye=tuple(float(v) for v in target + d * mid), target=tuple(float(v) for v in target))
            uvw = test.project(corners)
            inside = np.all(uvw[:, 2] > 0) and np.all(
                (uvw[:, 0] >= margin * width) & (uvw[:, 0] <= (1 - margin) * width)
                & (uvw[:, 1] >= margin * height) & (uvw[:, 1] <= (1 - margin) * height))
            near, far = (near, mid) if inside else (mid, far)
        cam = replace(cam, eye=tuple(float(v) for v in target + d * far), target=tuple(float(v) for v in target))
        uvw = cam.project(corners)
        du = (uvw[:, 0].min() + uvw[:, 0].max()) / 2 - width / 2
        dv = (uvw[:, 1].min() + uvw[:, 1].max()) / 2 - height / 2
        forward = -d
        right = np.cross(forward, np.asarray(cam.up, dtype=float))
        right /= np.linalg.norm(right)
        upv = np.cross(right, forward)
        scale = 2 * far * math.tan(math.radians(fov) / 2) / height  # metres per pixel at the target
        target = target + right * du * scale - upv * dv * scale
    return cam


# -------------------------------------------------------------------------------------------------- overlays --
@dataclass(frozen=True)
class Segment:
    a: Sequence[float]
    b: Sequence[float]
    colour: Colour = (230, 30, 30)
    width: int = 2


@dataclass(frozen=True)
class Box:
    """A wireframe box: `pose` (4x4 or a scene Pose) of its centre, `size` its full extents."""

    pose: object
    size: Sequence[float]
    colour: Colour = (30, 120, 230)
    width: int = 1


@dataclass(frozen=True)
class Point:
    p: Sequence[float]
    colour: Colour = (230, 30, 30)
    radius: int = 4


@dataclass(frozen=True)
class Label:
    p: Sequence[float]
    text: str
    colour: Colour = (20, 20, 20)
    size: int = 12
    offset: tuple[int, int] = field(default=(6, -6))  # pixels from the projected point to the text's corner


Overlay = Union[Segment, Box, Point, Label]


def _colour(c: Colour):
    if isinstance(c, str):
        return c
    vals = list(c)
    if any(isinstance(v, float) for v in vals) and all(0.0 <= v <= 1.0 for v in vals):
        vals = [int(round(v * 255)) for v in vals]
    return tuple(int(v) for v in vals)


def _font(size: int):
    for path in FONT_PATHS:
        try:
            return ImageFont.truetype(path, size)
        except OSError:
            continue
    return ImageFont.load_default()


def _pose(p) -> np.ndarray:
    if hasattr(p, "position") and hasattr(p, "orientation"):
        return pose_matrix(p.position, p.orientation)
    return np.asarray(p, dtype=float)


def _box_edges(pose, size) -> list[tuple[np.ndarray, np.ndarray]]:
    T = _pose(pose)
    h = np.asarray(size, dtype=float) / 2
    corners = {}
    for i in (-1, 1):
        for j in (-1, 1):
            for k in (-1, 1):
                corners[(i, j, k)] = T[:3, :3] @ (h * (i, j, k)) + T[:3, 3]
    edges = []
    for key, p in corners.items():
        for axis in range(3):
            if key[axis] == -1:
                other = list(key)
                other[axis] = 1
                edges.append((p, corners[tuple(other)]))
    return edges


def draw_overlays(image: Image.Image, camera: Camera, overlays: Sequence[Overlay]) -> Image.Image:
    """Draw the overlays on the image (in place) with the camera's projection.  Labels are drawn last, each
    where it overlaps no label drawn before it (`_place_labels`)."""
    draw = ImageDraw.Draw(image)
    labels: list[Label] = []

    def seg(a, b, colour, width):
        (ua, va, wa), (ub, vb, wb) = camera.project([a, b])
        if wa <= 0 or wb <= 0:
            return
        draw.line([(ua, va), (ub, vb)], fill=colour, width=max(1, int(width)))

    for o in overlays:
        if isinstance(o, Segment):
            seg(o.a, o.b, _colour(o.colour), o.width)
        elif isinstance(o, Box):
            for a, b in _box_edges(o.pose, o.size):
                seg(a, b, _colour(o.colour), o.width)
        elif isinstance(o, Point):
            u, v, w = camera.project([o.p])[0]
            if w > 0:
                r = max(1, int(o.radius))
                draw.ellipse([u - r, v - r, u + r, v + r], fill=_colour(o.colour))
        elif isinstance(o, Label):
            labels.append(o)
        else:
            raise TypeError(f"not an overlay: {o!r}")
    _place_labels(draw, image.size, camera, labels)
    return image


def _place_labels(draw: ImageDraw.ImageDraw, size: tuple[int, int], camera: Camera, labels: Sequence[Label]
                  ) -> list[tuple[float, float, float, float]]:
    """Each label at its offset from its point, or, where that would overlap a label already placed (or leave
    the image), at the first of a ring of other places around the point that does not, joined to its point by
    a thin line; labels with the same text at the same point are drawn once.  Returns the boxes taken (left,
    top, right, bottom), in the order drawn."""
    taken: list[tuple[float, float, float, float]] = []
    seen = set()
    for o in labels:
        u, v, w = camera.project([o.p])[0]
        if w <= 0 or (o.text, round(u), round(v)) in seen:
            continue
        seen.add((o.text, round(u), round(v)))
        font = _font(o.size)
        tw, th = draw.textlength(o.text, font=font), o.size + 4
        dx, dy = o.offset
        candidates = [(dx, dy - o.size)]
        for ring in (1, 2, 3, 4, 5):
            step = ring * (th + 2)
            candidates += [(dx, dy - o.size - step), (dx, dy - o.size + step), (-tw - dx, dy - o.size),
                           (-tw - dx, dy - o.size - step), (-tw - dx, dy - o.size + step)]
        best = None
        for need_inside in (True, False):  # inside the image if it can be, clear of the others in any case
            for cx, cy in candidates:
                box = (u + cx - 2, v + cy - 2, u + cx + tw + 2, v + cy + th)
                inside = box[0] >= 0 and box[1] >= 0 and box[2] <= size[0] and box[3] <= size[1]
                clear = all(box[2] <= t[0] or box[0] >= t[2] or box[3] <= t[1] or box[1] >= t[3] for t in taken)
                if clear and (inside or not need_inside):
                    best = (cx, cy, box)
                    break
            if best is not None:
                break
        if best is None:
            cx, cy = candidates[0]
            best = (cx, cy, (u + cx - 2, v + cy - 2, u + cx + tw + 2, v + cy + th))
        cx, cy, box = best
        taken.append(box)
        if (cx, cy) != candidates[0]:
            end = (u + cx, v + cy + th / 2) if cx >= 0 else (u + cx + tw, v + cy + th / 2)
            draw.line([(u, v), end], fill=_colour(o.colour), width=1)
        # a light halo keeps the text readable on any background
        draw.text((u + cx, v + cy), o.text, fill=_colour(o.colour), font=font, stroke_width=2,
                  stroke_fill=(255, 255, 255))
    return taken


# ----------------------------------------------------------------------------------------------- rendering --
def _snapshot(sim: SimWorld, camera: Camera, shadow: bool) -> tuple[np.ndarray, np.ndarray]:
    with quiet():
        _, _, rgba, _, seg = pb.getCameraImage(camera.width, camera.height, camera.view_matrix(),
                                               camera.projection_matrix(), renderer=pb.ER_TINY_RENDERER,
                                               lightDirection=[1.0, 1.5, 3.0], shadow=int(shadow),
                                               lightAmbientCoeff=0.55, lightDiffuseCoeff=0.5,
                                               lightSpecularCoeff=0.1, physicsClientId=sim.client)
    pixels = np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)[:, :, :3]
    return pixels.astype(float), np.asarray(seg).reshape(camera.height, camera.width)


def render(sim: SimWorld, camera: Camera | None = None, overlays: Sequence[Overlay] = (), *,
           shadow: bool = False, robot_alpha: float = 1.0, caption: str = "") -> Image.Image:
    """An RGB image of the world with TinyRenderer, overlays drawn on top.  `robot_alpha` < 1 draws the robot
    translucent (TinyRenderer has no transparency: the scene is rendered once more with the robot moved out of
    sight, and the robot's pixels of the first image blended over it), so that it hides nothing behind it.
    `caption`: a line (or a few) of text in a band along the image's bottom."""
    camera = camera or default_camera(sim)
    pixels, seg = _snapshot(sim, camera, shadow)
    if robot_alpha < 1.0 and sim.robot is not None:
        pos, orn = pb.getBasePositionAndOrientation(sim.robot, physicsClientId=sim.client)
        pb.resetBasePositionAndOrientation(sim.robot, [0.0, 0.0, -1000.0], orn, physicsClientId=sim.client)
        try:
            behind, _ = _snapshot(sim, camera, shadow)
        finally:
            pb.resetBasePositionAndOrientation(sim.robot, pos, orn, physicsClientId=sim.client)
        mine = ((seg & ((1 << 24) - 1)) == sim.robot) & (seg >= 0)
        pixels[mine] = robot_alpha * pixels[mine] + (1 - robot_alpha) * behind[mine]
    image = Image.fromarray(np.clip(pixels, 0, 255).astype(np.uint8), "RGB")
    draw_overlays(image, camera, overlays)
    if caption:
        draw_caption(image, caption)
    return image


def draw_caption(image: Image.Image, text: str, size: int = 13, max_lines: int = 4) -> Image.Image:
    """Text in a white band along the image's bottom (in place): wrapped to the width, at most `max_lines`
    lines (the last ending with '…' when the text is longer)."""
    draw = ImageDraw.Draw(image)
    font = _font(size)
    words, lines, line = text.split(), [], ""
    for word in words:
        trial = f"{line} {word}".strip()
        if line and draw.textlength(trial, font=font) > image.width - 16:
            lines.append(line)
            line = word
        else:
            line = trial
    if line:
        lines.append(line)
    if len(lines) > max_lines:
        lines = lines[:max_lines]
        while lines[-1] and draw.textlength(lines[-1] + " …", font=font) > image.width - 16:
            lines[-1] = lines[-1].rsplit(" ", 1)[0] if " " in lines[-1] else lines[-1][:-1]
        lines[-1] += " …"
    band = (size + 4) * len(lines) + 8
    overlay = Image.new("RGBA", (image.width, band), (255, 255, 255, 215))
    image.paste(overlay, (0, image.height - band), overlay)
    for k, line in enumerate(lines):
        draw.text((8, image.height - band + 4 + k * (size + 4)), line, fill=(20, 20, 20), font=font)
    return image


def render_png(sim: SimWorld, path: str | Path, camera: Camera | None = None, overlays: Sequence[Overlay] = (),
               *, shadow: bool = False, robot_alpha: float = 1.0, caption: str = "") -> Image.Image:
    """Render (see `render`) and write a PNG; returns the image."""
    image = render(sim, camera, overlays, shadow=shadow, robot_alpha=robot_alpha, caption=caption)
    image.save(str(path), format="PNG")
    return image


class GifRecorder:
    """Frames of a world while it steps (move_arm, move_linear, settle, step), written as an animated GIF.

    A frame is taken at the start and after every `every` physics steps (16 steps at 1/240 s: 15 frames per
    simulated second); playback is at most 15 fps (slower than real time when `every` is smaller).  `save()`
    (or the end of the `with` block) stops recording and writes the file.  `max_frames` caps the memory.
    `robot_alpha` < 1 draws the robot translucent (see `render`); `caption`, set while recording, is drawn
    along the bottom of the frames grabbed until it changes.

    Rendering is off the physics loop: a frame taken in the loop is only the world's state (every body's base
    pose and joint positions, `frames`), a few dozen numbers; a renderer process forked at the start (a copy of
    this world, PyBullet being in-process) sets each state and renders it with TinyRenderer while the physics goes
    on, and writes the GIF at `save()`.  The pictures are those the world itself would give: the same bodies,
    colours and camera, in the same state.  Where a process cannot be forked, the states are rendered at `save()`
    in this process, the world's own state being restored afterwards (`fork = False` asks for that).
    """

    fork = True

    def __init__(self, sim: SimWorld, path: str | Path, every: int = 16, camera: Camera | None = None, *,
                 width: int = 320, height: int = 240, overlays: Sequence[Overlay] = (), max_frames: int = 900,
                 shadow: bool = False, robot_alpha: float = 1.0) -> None:
        self.sim, self.path, self.every = sim, Path(path), max(1, int(every))
        self.camera = camera.sized(width, height) if camera is not None else default_camera(sim, width, height)
        self.overlays = tuple(overlays)
        self.max_frames = max_frames
        self.shadow = shadow
        self.robot_alpha = robot_alpha
        self.caption = ""  # drawn along each frame's bottom (what is running), set by the caller as it goes
        self.frames: list[tuple] = []  # the states taken, one per frame, each with the caption then shown
        self._count = 0
        self._recording = True
        self._joints = _moving_joints(sim.client)
        self._worker = _RenderWorker.start(self)
        self.grab()
        sim.add_step_hook(self._hook)

    def _hook(self, sim: SimWorld) -> None:
        self._count += 1
        if self._count % self.every == 0:
            self.grab()

    def grab(self) -> None:
        if len(self.frames) < self.max_frames:
            frame = (_state(self.sim.client, self._joints), self.caption)
            self.frames.append(frame)
            if self._worker is not None and not self._worker.send(frame):
                self._worker = None  # the renderer is gone: the frames are rendered at save()

    @property
    def fps(self) -> float:
        return min(15.0, 1.0 / (self.every * self.sim.time_step))

    @property
    def frame_ms(self) -> int:
        """A frame's duration: GIF counts in centiseconds, so rounded up to 10 ms (15 fps -> 70 ms)."""
        return int(math.ceil(1000 / self.fps / 10 - 1e-9)) * 10

    def save(self) -> Path:
        if self._recording:
            self.sim.remove_step_hook(self._hook)
            self._recording = False
        if not self.frames:
            raise ValueError("no frames recorded")
        worker, self._worker = self._worker, None
        if worker is not None and worker.finish(len(self.frames)):
            return self.path
        now = _state(self.sim.client, self._joints)
        try:
            images = []
            for state, caption in self.frames:
                _set_state(self.sim.client, state)
                images.append(render(self.sim, self.camera, self.overlays, shadow=self.shadow,
                                     robot_alpha=self.robot_alpha, caption=caption))
        finally:
            _set_state(self.sim.client, now)
        write_gif(images, self.path, self.frame_ms)
        return self.path

    def __enter__(self) -> "GifRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.save()


def with_inset(sim: SimWorld, image: Image.Image, boxes: Sequence[tuple[np.ndarray, np.ndarray]], *,
               fraction: float = 0.36, robot_alpha: float = 0.35, key: Sequence[tuple[Colour, str]] = ()
               ) -> Image.Image:
    """The image with a panel on its right (so that it hides nothing of the scene): a top-down view of
    `boxes` (the task's bounding boxes), `fraction` of the image's width, +x (away from the robot, when it
    faces +x) up and +y to the left, with a scale bar and the extents shown; under it the colour `key`."""
    w = max(80, int(image.width * fraction))
    h = max(60, int(w * 0.75))
    cam = fit_camera(boxes, w, h, direction=(0.0, 0.0, 1.0), up=(1.0, 0.0, 0.0), fov=30.0, margin=0.08)
    inset = render(sim, cam, robot_alpha=robot_alpha)
    draw = ImageDraw.Draw(inset)
    dist = float(np.linalg.norm(np.subtract(cam.eye, cam.target)))
    per_px = 2 * dist * math.tan(math.radians(cam.fov) / 2) / h  # metres per pixel at the target's height
    bar = next((L for L in (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0) if L / per_px >= w / 5), 2.0)
    px = bar / per_px
    font = _font(11)
    x0, y0 = 8, h - 12
    draw.rectangle([x0 - 3, y0 - 17, x0 + px + 3 + draw.textlength(f" {bar:g} m", font=font), y0 + 5],
                   fill=(255, 255, 255))
    draw.line([(x0, y0), (x0 + px, y0)], fill=(0, 0, 0), width=3)
    draw.line([(x0, y0 - 5), (x0, y0 + 3)], fill=(0, 0, 0), width=1)
    draw.line([(x0 + px, y0 - 5), (x0 + px, y0 + 3)], fill=(0, 0, 0), width=1)
    draw.text((x0 + px + 4, y0 - 12), f"{bar:g} m", fill=(0, 0, 0), font=font)
    span_x, span_y = per_px * h, per_px * w  # the view's extent along x (image up) and y (image left)
    head = f"top view: {span_y:.2f} m (y) × {span_x:.2f} m (x, up)"
    draw.rectangle([0, 0, draw.textlength(head, font=font) + 8, 15], fill=(255, 255, 255))
    draw.text((4, 1), head, fill=(0, 0, 0), font=font)
    draw.rectangle([0, 0, w - 1, h - 1], outline=(60, 60, 60), width=1)
    out = Image.new("RGB", (image.width + w + 12, image.height), (255, 255, 255))
    out.paste(image, (0, 0))
    out.paste(inset, (image.width + 6, 6))
    panel = ImageDraw.Draw(out)
    font = _font(12)
    y = h + 16
    for colour, text in key:
        panel.rectangle([image.width + 8, y + 2, image.width + 20, y + 14], fill=_colour(colour))
        words, line = text.split(), ""
        for word in words:  # wrapped to the panel's width
            if line and panel.textlength(f"{line} {word}", font=font) > w - 22:
                panel.text((image.width + 26, y), line, fill=(20, 20, 20), font=font)
                y += 16
                line = word
            else:
                line = f"{line} {word}".strip()
        panel.text((image.width + 26, y), line, fill=(20, 20, 20), font=font)
        y += 20
    return out


def write_gif(images: Sequence[Image.Image], path: str | Path, frame_ms: int) -> None:
    """An animated GIF of the images (an adaptive 128-colour palette each), `frame_ms` a frame, looping."""
    frames = [f.convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for f in images]
    frames[0].save(str(path), format="GIF", save_all=True, append_images=frames[1:], duration=frame_ms, loop=0,
                   optimize=False, disposal=1)


def _moving_joints(client: int) -> tuple[tuple[int, tuple[int, ...]], ...]:
    """Every body of the world and the indices of its joints that move (not fixed)."""
    out = []
    for i in range(pb.getNumBodies(physicsClientId=client)):
        b = pb.getBodyUniqueId(i, physicsClientId=client)
        joints = tuple(j for j in range(pb.getNumJoints(b, physicsClientId=client))
                       if pb.getJointInfo(b, j, physicsClientId=client)[2] != pb.JOINT_FIXED)
        out.append((b, joints))
    return tuple(out)


def _state(client: int, joints) -> tuple:
    """What a frame shows: each body's base pose and its moving joints' positions."""
    out = []
    for b, js in joints:
        pos, orn = pb.getBasePositionAndOrientation(b, physicsClientId=client)
        q = tuple(s[0] for s in pb.getJointStates(b, js, physicsClientId=client)) if js else ()
        out.append((b, pos, orn, js, q))
    return tuple(out)


def _set_state(client: int, state: tuple) -> None:
    for b, pos, orn, js, q in state:
        pb.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=client)
        for j, x in zip(js, q):
            pb.resetJointState(b, j, x, physicsClientId=client)


class _RenderWorker:
    """The renderer process of a GifRecorder: forked with a copy of the world, it renders each state it is sent
    and writes the GIF when told the number of frames; `send` and `finish` say False when it failed."""

    def __init__(self, proc, conn) -> None:
        self.proc, self.conn = proc, conn

    @classmethod
    def start(cls, recorder: GifRecorder) -> "_RenderWorker | None":
        import multiprocessing as mp
        import os

        if not recorder.fork or not hasattr(os, "fork"):
            return None
        try:
            ctx = mp.get_context("fork")
            states = ctx.Queue()  # a feeder thread sends: the physics loop never waits for the renderer
            parent, child = ctx.Pipe()
            args = (states, child, recorder.sim, recorder.camera, recorder.overlays, recorder.shadow,
                    recorder.robot_alpha, str(recorder.path), recorder.frame_ms)
            proc = ctx.Process(target=_render_frames, args=args, daemon=True, name="affpddl-gif")
            proc.start()
        except (OSError, ValueError):
            return None
        child.close()
        worker = cls(proc, parent)
        worker.states = states
        return worker

    def send(self, frame: tuple) -> bool:
        if not self.proc.is_alive():
            self._stop()
            return False
        self.states.put(frame)
        return True

    def finish(self, n: int) -> bool:
        """Tell the renderer to write the GIF of `n` frames; True when it did."""
        ok = False
        try:
            self.states.put(("save", n))
            while self.proc.is_alive() or self.conn.poll():
                if self.conn.poll(0.2):
                    ok = self.conn.recv() == ("saved", n)
                    break
        except (OSError, ValueError, EOFError):
            ok = False
        self._stop()
        return ok

    def _stop(self) -> None:
        try:
            self.conn.close()
            self.states.close()
        except OSError:
            pass
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()


def _render_frames(states, conn, sim: SimWorld, camera: Camera, overlays, shadow: bool, robot_alpha: float,
                   path: str, frame_ms: int) -> None:
    """The renderer process's body (see _RenderWorker)."""
    images: list[Image.Image] = []
    try:
        while True:
            msg = states.get()
            if isinstance(msg, tuple) and len(msg) == 2 and msg[0] == "save":
                if msg[1] != len(images) or not images:
                    conn.send(("failed", len(images)))
                    return
                write_gif(images, path, frame_ms)
                conn.send(("saved", len(images)))
                return
            state, caption = msg
            _set_state(sim.client, state)
            images.append(render(sim, camera, overlays, shadow=shadow, robot_alpha=robot_alpha, caption=caption))
    except (EOFError, OSError):
        return
    except Exception as exc:  # reported as a failed save; the recorder then renders in its own process
        try:
            conn.send(("failed", repr(exc)))
        except OSError:
            pass
