"""Draw what each working end of a few tools is for (docs/ends.md): python tools/ends_pictures.py OUT_DIR

Each tool is built from primitives lying in its x-y plane (handle along +x from 0), analysed from its surface
alone (describe_tool) and drawn from above: the surface in grey, every flat end in colour with an arrow along
the push it makes (blue: tilted at most 60° from the axis, a push held by the handle; light blue: more, a push
across the tool), a hook's inner face in orange with an arrow back along the pull, and the end-on grasp
region at the far end of the axis in green (the palm-side 25 mm the judge's end-on hold takes).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from affpddl.semattach.shapes import describe_tool  # noqa: E402
from affpddl.semattach.shapes.parts import union_primitives  # noqa: E402

import shapes_fixtures as fx  # noqa: E402
import test_ends as fam  # noqa: E402

TOOLS = {
    "stick": fam.stick(0.40, 0.012),
    "l-hook-30": fam.l_hook(30),
    "l-hook-90": fam.l_hook(90),
    "l-hook-150": fam.l_hook(150),
    "t-bar": fam.t_bar(),
    "rake": fam.rake(),
    "spatula": fam.spatula(),
    "hammer": fx.hammer()[0],
    "skillet": [fx.cyl(0.130, (0.305, 0, -0.0225), (0.305, 0, 0.0225), sections=48),
                fx.box((0.175, 0.030, 0.020), (0.0875, 0, 0.0125))],
}
W, H, MARGIN = 360, 220, 34


def draw(name: str, prims, out: Path) -> None:
    mesh = union_primitives(prims)
    d = describe_tool(mesh)
    V = np.asarray(mesh.vertices)
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    s = min((W - 2 * MARGIN) / (hi[0] - lo[0]), (H - 2 * MARGIN) / max(hi[1] - lo[1], 1e-3))
    mid = (lo + hi) / 2

    def px(p):
        p = np.asarray(p, float)
        return (W / 2 + (p[0] - mid[0]) * s, H / 2 - (p[1] - mid[1]) * s)

    img = Image.new("RGB", (W, H), "white")
    g = ImageDraw.Draw(img)
    F = np.asarray(mesh.faces)
    order = np.argsort(V[F].mean(axis=1)[:, 2])  # painter's order, bottom first
    normals = np.asarray(mesh.face_normals)
    colour = {}
    for f in d.flats:
        c = (40, 90, 220) if f.tilt <= 60 + 1e-6 else (150, 190, 240)
        for k in f.faces:
            colour[k] = c
    for h in d.hooks:
        if h.inner is not None:
            for k in h.inner.faces:
                colour[int(k)] = (240, 140, 30)
    for k in order:
        shade = int(170 + 60 * abs(normals[k][2]))
        g.polygon([px(p) for p in V[F[k]]], fill=colour.get(int(k), (shade, shade, shade)))
    for k in colour:  # faces seen edge-on from above: their outline
        P = [px(p) for p in V[F[k]]]
        g.line(P + [P[0]], fill=colour[k], width=2)
    for f in d.flats:
        _arrow(g, px(f.centre), px(np.asarray(f.centre) + 0.05 * np.asarray(f.normal)),
               (40, 90, 220) if f.tilt <= 60 + 1e-6 else (150, 190, 240))
    ax = np.asarray(d.axis)
    for h in d.hooks:
        if h.inner is not None:
            c = np.asarray(h.inner.centre)
            _arrow(g, px(c), px(c - 0.05 * h.sign * ax), (240, 140, 30))
    c0 = V.mean(axis=0)
    for sign in (1, -1):  # the end-on grasp region of a use at the other end
        s_rear = float((V @ ax).min() if sign > 0 else (V @ ax).max())
        a = c0 + (s_rear - float(c0 @ ax)) * ax
        g.line([px(a), px(a + sign * 0.025 * ax)], fill=(30, 160, 60), width=5)
    g.text((6, 4), name, fill=(0, 0, 0))
    img.quantize(colors=32).save(out, optimize=True)


def _arrow(g, a, b, colour):
    g.line([a, b], fill=colour, width=2)
    v = np.subtract(b, a)
    n = np.hypot(*v) or 1.0
    u = v / n
    w = np.array([-u[1], u[0]])
    tip = np.asarray(b)
    g.polygon([tuple(tip), tuple(tip - 7 * u + 4 * w), tuple(tip - 7 * u - 4 * w)], fill=colour)


def main(argv: list[str]) -> int:
    out = Path(argv[0] if argv else "docs/img")
    out.mkdir(parents=True, exist_ok=True)
    for name, prims in TOOLS.items():
        draw(name, prims, out / f"ends-{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
