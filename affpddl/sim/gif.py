"""Animated GIFs of a SimWorld while it steps: the world's state taken in the physics loop, the frames rendered
off it in a forked process (or, where none can be forked, at the end in this one), and the GIF written.

    with GifRecorder(sim, "push.gif"):
        sim.move_linear(model, q, goal)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

from PIL import Image

from affpddl.sim.annotations import Overlay
from affpddl.sim.camera import Camera, default_camera
from affpddl.sim.physics import pb
from affpddl.sim.render import render
from affpddl.sim.world import SimWorld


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
