"""The evaluation's pictures, drawn with Pillow: success heat maps per template, and time histograms.

See affpddl.evaluate.report for what they show.  Deterministic: the same records give the same pixels.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

CELL = 44
PAD = 10
GREY = (200, 200, 200)


def _font():
    return ImageFont.load_default()


def _colour(fraction: float) -> tuple[int, int, int]:
    return (int(220 * (1 - fraction)) + 20, int(190 * fraction) + 30, 40)


def _label(value) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def _order(v):
    """Numbers by value, then names."""
    return (True, v, 0.0) if isinstance(v, str) else (False, "", float(v))


def _panel(family: str, records: list[dict]):
    """(title, x axis (name, values), y axis or None, {(x, y): [records]}) for one family's nominal trials."""
    params: dict[str, set] = defaultdict(set)
    for r in records:
        for k, v in (r.get("tool_params") or {}).items():
            if k != "file":
                params[k].add(v)
    varying = [k for k, vs in sorted(params.items()) if len(vs) > 1]
    placements = sorted({r.get("placement", "") for r in records})
    if not varying:
        xs = ("placement", placements)
        ys = None
    else:
        xs = (varying[0], sorted(params[varying[0]], key=_order))
        ys = (varying[1], sorted(params[varying[1]], key=_order)) if len(varying) > 1 else None
    cells: dict[tuple, list] = defaultdict(list)
    for r in records:
        p = r.get("tool_params") or {}
        x = r.get("placement", "") if not varying else p.get(xs[0])
        y = p.get(ys[0]) if ys else None
        cells[(x, y)].append(r)
    return family, xs, ys, cells


def _mark(rs: list[dict]) -> tuple[tuple[int, int, int], str]:
    accepted = [r for r in rs if r["verdict"] == "accepted"]
    if accepted:
        ok = sum(bool(r["sim"] and r["sim"]["success"]) for r in accepted)
        frac = ok / len(rs)
        return _colour(frac), f"{ok}/{len(rs)}"
    letters = {"rejected": "R", "limit": "L", "error": "E"}
    return GREY, "".join(sorted({letters.get(r["verdict"], "X") for r in rs}))


def heatmaps(out: Path, records: list[dict]) -> list[Path]:
    font = _font()
    nominal = [r for r in records if r["k"] == 0]
    written = []
    by_template: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for r in nominal:
        by_template[r.get("template", "?")][r.get("family", "?")].append(r)
    for template, families in sorted(by_template.items()):
        panels = [_panel(f, rs) for f, rs in sorted(families.items())]
        width = max(PAD * 2 + 90 + CELL * len(p[1][1]) for p in panels)
        heights = [PAD * 3 + 28 + CELL * (len(p[2][1]) if p[2] else 1) for p in panels]
        img = Image.new("RGB", (max(width, 360), sum(heights) + 30), "white")
        draw = ImageDraw.Draw(img)
        draw.text((PAD, 6), f"{template}: succeeded / cells (grey: no accepted plan; R rejected, L limit)",
                  fill="black", font=font)
        top = 26
        for (family, xs, ys, cells), h in zip(panels, heights):
            title = f"{family}: x = {xs[0]}" + (f", y = {ys[0]}" if ys else "")
            draw.text((PAD, top), title, fill="black", font=font)
            y_values = ys[1] if ys else [None]
            for j, yv in enumerate(y_values):
                y0 = top + 14 + j * CELL
                if ys:
                    draw.text((PAD, y0 + CELL // 2 - 5), _label(yv), fill="black", font=font)
                for i, xv in enumerate(xs[1]):
                    x0 = PAD + 90 + i * CELL
                    rs = cells.get((xv, yv), [])
                    colour, text = _mark(rs) if rs else ((255, 255, 255), "")
                    draw.rectangle([x0, y0, x0 + CELL - 2, y0 + CELL - 2], fill=colour, outline="black")
                    draw.text((x0 + 4, y0 + CELL // 2 - 5), text, fill="black", font=font)
            yl = top + 14 + len(y_values) * CELL
            for i, xv in enumerate(xs[1]):
                draw.text((PAD + 90 + i * CELL + 2, yl + 2), _label(xv)[:7], fill="black", font=font)
            top += h
        path = out / f"heatmap-{template}.png"
        img.save(path)
        written.append(path)
    return written


def _histogram(draw, font, x0: int, y0: int, w: int, h: int, values: list[float], title: str) -> None:
    draw.text((x0, y0), title, fill="black", font=font)
    if not values:
        draw.text((x0, y0 + 20), "no data", fill="black", font=font)
        return
    hi = max(values) or 1.0
    bins = 20
    counts = [0] * bins
    for v in values:
        counts[min(bins - 1, int(v / hi * bins))] += 1
    top = max(counts)
    bw = w / bins
    base = y0 + h
    for i, c in enumerate(counts):
        bh = (h - 30) * c / top
        draw.rectangle([x0 + i * bw, base - bh, x0 + (i + 1) * bw - 2, base], fill=(70, 110, 180))
    draw.line([x0, base, x0 + w, base], fill="black")
    draw.text((x0, base + 4), "0 s", fill="black", font=font)
    draw.text((x0 + w - 50, base + 4), f"{hi:.1f} s", fill="black", font=font)
    draw.text((x0 + w // 2 - 30, y0 + 14), f"n = {len(values)}, max bin {top}", fill="black", font=font)


def times(out: Path, records: list[dict]) -> Path:
    from affpddl.evaluate.report import decision_time

    font = _font()
    decisions = [t for t in (decision_time(r) for r in records) if t is not None]
    sims = [r["times"]["simulate"] for r in records if (r.get("times") or {}).get("simulate") is not None]
    img = Image.new("RGB", (900, 280), "white")
    draw = ImageDraw.Draw(img)
    _histogram(draw, font, 20, 10, 400, 230, decisions, "time per decision (parse + geometry + search)")
    _histogram(draw, font, 470, 10, 400, 230, sims, "time per simulation")
    path = out / "times.png"
    img.save(path)
    return path
