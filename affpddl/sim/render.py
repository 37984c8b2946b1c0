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

from affpddl.sim.world import SimWorld, pb, pose_matrix, quiet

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


def default_camera(sim: SimWorld, width: int = 640, height: int = 480, *,
                   direction: Sequence[float] = (0.85, 0.75, 1.0), fov: float = 40.0) -> Camera:
    """A camera from the front-left above (the robot faces +x; its left is +y; elevation ≈ 42°) that frames the
    robot, the obstacles and the bodies: the corners of their bounding boxes, cut 0.1 m below the lowest body (a
    table's legs are not of interest), fit in the image."""
    c = sim.client
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    ids = list(sim.obstacles.values()) + list(sim.bodies.values())
    boxes = [pb.getAABB(i, -1, physicsClientId=c) for i in ids]
    if sim.robot is not None:
        n = pb.getNumJoints(sim.robot, physicsClientId=c)
        boxes += [pb.getAABB(sim.robot, j, physicsClientId=c) for j in range(-1, n)]
    for a, b in boxes:
        lo, hi = np.minimum(lo, a), np.maximum(hi, b)
    if not np.all(np.isfinite(lo)):
        return Camera(width=width, height=height, fov=fov)
    if sim.bodies:
        lowest = min(pb.getAABB(i, -1, physicsClientId=c)[0][2] for i in sim.bodies.values())
        lo[2] = max(lo[2], lowest - 0.1)
    centre = (lo + hi) / 2
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    cam = Camera((0.0, 0.0, 0.0), tuple(float(v) for v in centre), width=width, height=height, fov=fov)
    corners = np.array([[x, y, max(z, lo[2])] for a, b in boxes for x in (a[0], b[0]) for y in (a[1], b[1])
                        for z in (a[2], b[2])])
    # The distance at which every corner of every bounding box is inside the image with a 5 % margin
    # (bisection), then the camera shifted sideways so that the corners' picture is centred; three rounds.
    target = centre.copy()
    for _ in range(3):
        near, far = 0.1, 50.0
        for _ in range(40):
            mid = (near + far) / 2
            test = replace(cam, eye=tuple(float(v) for v in target + d * mid), target=tuple(float(v) for v in target))
            uvw = test.project(corners)
            inside = np.all(uvw[:, 2] > 0) and np.all((uvw[:, 0] >= 0.05 * width) & (uvw[:, 0] <= 0.95 * width)
                                                       & (uvw[:, 1] >= 0.05 * height) & (uvw[:, 1] <= 0.95 * height))
            near, far = (near, mid) if inside else (mid, far)
        cam = replace(cam, eye=tuple(float(v) for v in target + d * far), target=tuple(float(v) for v in target))
        uvw = cam.project(corners)
        du = (uvw[:, 0].min() + uvw[:, 0].max()) / 2 - width / 2
        dv = (uvw[:, 1].min() + uvw[:, 1].max()) / 2 - height / 2
        forward = -d
        right = np.cross(forward, np.asarray(cam.up, dtype=float))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        scale = 2 * far * math.tan(math.radians(fov) / 2) / height  # metres per pixel at the target
        target = target + right * du * scale - up * dv * scale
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
    """Draw the overlays on the image (in place) with the camera's projection."""
    draw = ImageDraw.Draw(image)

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
            u, v, w = camera.project([o.p])[0]
            if w > 0:
                x, y = u + o.offset[0], v + o.offset[1] - o.size
                font = _font(o.size)
                # a light halo keeps the text readable on any background
                draw.text((x, y), o.text, fill=_colour(o.colour), font=font, stroke_width=2,
                          stroke_fill=(255, 255, 255))
        else:
            raise TypeError(f"not an overlay: {o!r}")
    return image


# ----------------------------------------------------------------------------------------------- rendering --
def render(sim: SimWorld, camera: Camera | None = None, overlays: Sequence[Overlay] = (), *,
           shadow: bool = False) -> Image.Image:
    """An RGB image of the world with TinyRenderer, overlays drawn on top."""
    camera = camera or default_camera(sim)
    with quiet():
        _, _, rgba, _, _ = pb.getCameraImage(camera.width, camera.height, camera.view_matrix(),
                                             camera.projection_matrix(), renderer=pb.ER_TINY_RENDERER,
                                             lightDirection=[1.0, 1.5, 3.0], shadow=int(shadow),
                                             lightAmbientCoeff=0.55, lightDiffuseCoeff=0.5,
                                             lightSpecularCoeff=0.1, physicsClientId=sim.client)
    pixels = np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)
    image = Image.fromarray(pixels[:, :, :3].copy(), "RGB")
    return draw_overlays(image, camera, overlays)


def render_png(sim: SimWorld, path: str | Path, camera: Camera | None = None, overlays: Sequence[Overlay] = (),
               *, shadow: bool = False) -> Image.Image:
    """Render (see `render`) and write a PNG; returns the image."""
    image = render(sim, camera, overlays, shadow=shadow)
    image.save(str(path), format="PNG")
    return image


class GifRecorder:
    """Frames of a world while it steps (move_arm, move_linear, settle, step), written as an animated GIF.

    A frame is taken at the start and after every `every` physics steps (16 steps at 1/240 s: 15 frames per
    simulated second); playback is at most 15 fps (slower than real time when `every` is smaller).  `save()`
    (or the end of the `with` block) stops recording and writes the file.  `max_frames` caps the memory.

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
                 shadow: bool = False) -> None:
        self.sim, self.path, self.every = sim, Path(path), max(1, int(every))
        self.camera = camera.sized(width, height) if camera is not None else default_camera(sim, width, height)
        self.overlays = tuple(overlays)
        self.max_frames = max_frames
        self.shadow = shadow
        self.frames: list[tuple] = []  # the states taken, one per frame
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
            state = _state(self.sim.client, self._joints)
            self.frames.append(state)
            if self._worker is not None and not self._worker.send(state):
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
            for state in self.frames:
                _set_state(self.sim.client, state)
                images.append(render(self.sim, self.camera, self.overlays, shadow=self.shadow))
        finally:
            _set_state(self.sim.client, now)
        write_gif(images, self.path, self.frame_ms)
        return self.path

    def __enter__(self) -> "GifRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.save()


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
                    str(recorder.path), recorder.frame_ms)
            proc = ctx.Process(target=_render_frames, args=args, daemon=True, name="affpddl-gif")
            proc.start()
        except (OSError, ValueError):
            return None
        child.close()
        worker = cls(proc, parent)
        worker.states = states
        return worker

    def send(self, state: tuple) -> bool:
        if not self.proc.is_alive():
            self._stop()
            return False
        self.states.put(state)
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


def _render_frames(states, conn, sim: SimWorld, camera: Camera, overlays, shadow: bool, path: str,
                   frame_ms: int) -> None:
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
            _set_state(sim.client, msg)
            images.append(render(sim, camera, overlays, shadow=shadow))
    except (EOFError, OSError):
        return
    except Exception as exc:  # reported as a failed save; the recorder then renders in its own process
        try:
            conn.send(("failed", repr(exc)))
        except OSError:
            pass
