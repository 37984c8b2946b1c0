"""What is drawn over a picture: 3D overlay primitives (segments, wireframe boxes, points, labels) projected
with the camera the picture was taken with, labels placed clear of each other, and a caption band.

Overlays are not occluded by the scene (a point lands on the pixel of the surface it names, and is drawn over
it).  Colours are anything Pillow understands ("red", "#ff0000", (255, 0, 0)) or an RGB(A) tuple of floats in
0..1.  A pose is a 4x4 matrix or a scene Pose (position, orientation quaternion x, y, z, w).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence, Union

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from affpddl.sim.camera import Camera
from affpddl.sim.physics import pose_matrix

Colour = Union[str, Sequence[float], Sequence[int]]

FONT_PATHS = ("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "DejaVuSans.ttf")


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
