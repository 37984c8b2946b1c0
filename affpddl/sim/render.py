"""Pictures of a SimWorld: PyBullet's TinyRenderer (software, no GPU, no display) and Pillow.

    from affpddl.sim.render import render_png, Point, Segment, Box, Label
    render_png(sim, "scene.png", overlays=[Point(can_centre, "red"), Label(can_centre, "can")])

This module takes the scene's picture (`render`, `render_png`, and `with_inset`'s top-down panel); the camera and
its framings are in sim/camera.py, the overlays, labels and captions drawn over a picture in sim/annotations.py
(their names are importable from here too), animated GIFs in sim/gif.py.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw

from affpddl.sim.annotations import (
    Box, Colour, Label, Overlay, Point, Segment, _colour, _font, draw_caption, draw_overlays)
from affpddl.sim.camera import Camera, bounding_boxes, default_camera, fit_camera, task_camera
from affpddl.sim.physics import pb, quiet
from affpddl.sim.world import SimWorld

__all__ = ["Box", "Camera", "Colour", "Label", "Overlay", "Point", "Segment", "bounding_boxes", "default_camera",
           "draw_caption", "draw_overlays", "fit_camera", "render", "render_png", "task_camera", "with_inset"]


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


def render_png(sim: SimWorld, path: str | Path, camera: Camera | None = None, overlays: Sequence[Overlay] = (),
               *, shadow: bool = False, robot_alpha: float = 1.0, caption: str = "") -> Image.Image:
    """Render (see `render`) and write a PNG; returns the image."""
    image = render(sim, camera, overlays, shadow=shadow, robot_alpha=robot_alpha, caption=caption)
    image.save(str(path), format="PNG")
    return image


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
