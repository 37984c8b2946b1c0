"""Pictures of behaviour trees (affpddl.bt.model): SVG text, and the same drawing as a PNG with Pillow.

The usual drawing (Colledanchise & Ögren's notation, which the thesis follows):

* Sequence "→" and Fallback "?" as boxes; the reactive ones (BT.CPP's ReactiveSequence / ReactiveFallback) carry
  the plain symbol, those with memory (BT.CPP's Sequence / Fallback, which do not re-tick finished children) the
  symbol with a star, "→*" and "?*".  A node's `name` is written under its symbol.
* Decorators as diamonds: Inverter "¬", RetryUntilSuccessful "↻ n" ("↻ ∞" for -1).
* Conditions as ellipses, actions as rectangles, labelled as `affpddl.bt.model.label` does (`id(args)*link`).
* Edges top-down from a parent's bottom to its children's tops.

Layout: each level one row; the leaves in their left-to-right order, each subtree given the width of its widest
row of leaves (or of its own node, if wider); a parent is centred over its first and last children.  Text widths
are those of a 12 px monospace font (7.2 px per character), so the layout needs no font at all, and the SVG is
byte-stable: the same tree gives the same bytes (coordinates written with one decimal, no timestamps).  Every
text is XML-escaped; each node has a <title> with its path (`affpddl.bt.model.walk`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from affpddl.bt import model as bt

CHAR_W = 7.2  # px per character of a 12 px monospace font
FONT_SIZE = 12
SYMBOL_SIZE = 18
LEVEL_GAP = 72.0  # px from one row's top to the next
SIBLING_GAP = 16.0
MARGIN = 16.0
LEAF_H = 30.0
CONTROL_W, CONTROL_H, CONTROL_NAMED_H = 40.0, 30.0, 44.0
DECORATOR = 44.0  # a diamond's width and height

FILL = {"control": "#eeeeee", "decorator": "#fbf3d5", "condition": "#dcf0dc", "action": "#dbe6f8"}
STROKE = "#333333"
FONT_FILES = ("/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf", "DejaVuSansMono.ttf")


@dataclass
class _Box:
    node: bt.Node
    path: str
    kind: str  # control | decorator | condition | action
    symbol: str  # the big text of a control node or decorator
    text: str  # the label (leaves) or the name (composites), may be ""
    w: float
    h: float
    depth: int
    x: float = 0.0  # centre
    y: float = 0.0  # top
    children: tuple["_Box", ...] = ()
    span: float = 0.0  # the subtree's width


def _describe(node: bt.Node) -> tuple[str, str, str]:
    """kind, symbol, text"""
    if isinstance(node, bt.Condition):
        return "condition", "", bt.label(node)
    if isinstance(node, bt.Action):
        return "action", "", bt.label(node)
    if isinstance(node, bt.Sequence):
        return "control", "→" if node.reactive else "→*", node.name or ""
    if isinstance(node, bt.Fallback):
        return "control", "?" if node.reactive else "?*", node.name or ""
    if isinstance(node, bt.Inverter):
        return "decorator", "¬", node.name or ""
    if isinstance(node, bt.RetryUntilSuccessful):
        n = "∞" if node.num_attempts == -1 else str(node.num_attempts)
        return "decorator", f"↻ {n}", node.name or ""
    raise TypeError(f"not a behaviour-tree node: {node!r}")


def _build(node: bt.Node, path: str, depth: int) -> _Box:
    kind, symbol, text = _describe(node)
    tw = len(text) * CHAR_W
    if kind in ("condition", "action"):
        w = max(56.0, tw + (34.0 if kind == "condition" else 18.0))
        h = LEAF_H
    elif kind == "control":
        w = max(CONTROL_W, tw + 14.0)
        h = CONTROL_NAMED_H if text else CONTROL_H
    else:
        w = h = DECORATOR
    box = _Box(node, path, kind, symbol, text, w, h, depth)
    box.children = tuple(_build(kid, kid_path, depth + 1) for kid_path, kid in bt.child_paths(path, node))
    if kind == "decorator" and text:  # a named decorator: the name sits beside the diamond
        box.w = DECORATOR + 8.0 + tw
    kids = sum(c.span for c in box.children) + SIBLING_GAP * max(0, len(box.children) - 1)
    box.span = max(box.w, kids)
    return box


def _place(box: _Box, left: float) -> None:
    box.y = MARGIN + box.depth * LEVEL_GAP
    if not box.children:
        box.x = left + box.span / 2
        return
    kids = sum(c.span for c in box.children) + SIBLING_GAP * (len(box.children) - 1)
    cursor = left + (box.span - kids) / 2
    for c in box.children:
        _place(c, cursor)
        cursor += c.span + SIBLING_GAP
    centre = (box.children[0].x + box.children[-1].x) / 2
    box.x = min(max(centre, left + box.w / 2), left + box.span - box.w / 2)


def _boxes(root: _Box) -> list[_Box]:
    out, stack = [], [root]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(b.children))
    return out


def layout(tree: bt.Tree | bt.Node) -> tuple[list[_Box], float, float]:
    """Every node's box (depth first, parents first), and the picture's width and height."""
    root_node = tree.root if isinstance(tree, bt.Tree) else tree
    root = _build(root_node, bt.label(root_node), 0)
    _place(root, MARGIN)
    boxes = _boxes(root)
    width = root.span + 2 * MARGIN
    height = max(b.y + b.h for b in boxes) + MARGIN
    return boxes, width, height


def _f(v: float) -> str:
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


# ------------------------------------------------------------------------------------------------------- SVG --
def tree_svg(tree: bt.Tree | bt.Node) -> str:
    """The tree as an SVG document (a str; byte-stable)."""
    boxes, width, height = layout(tree)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" height="{_f(height)}" '
        f'viewBox="0 0 {_f(width)} {_f(height)}" font-family="DejaVu Sans Mono, Menlo, Consolas, monospace" '
        f'font-size="{FONT_SIZE}">',
        f'<rect x="0" y="0" width="{_f(width)}" height="{_f(height)}" fill="#ffffff"/>',
        f'<g stroke="{STROKE}" stroke-width="1.2" fill="none">',
    ]
    for b in boxes:
        for c in b.children:
            out.append(f'<line x1="{_f(b.x)}" y1="{_f(_bottom(b))}" x2="{_f(c.x)}" y2="{_f(c.y)}"/>')
    out.append("</g>")
    for b in boxes:
        out.append(f'<g class="{b.kind}"><title>{escape(b.path)}</title>')
        out.extend(_svg_node(b))
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _bottom(b: _Box) -> float:
    return b.y + b.h


def _svg_node(b: _Box) -> list[str]:
    fill, x, y, w, h = FILL[b.kind], b.x, b.y, b.w, b.h
    attrs = f'fill="{fill}" stroke="{STROKE}" stroke-width="1.2"'
    if b.kind == "condition":
        return [f'<ellipse cx="{_f(x)}" cy="{_f(y + h / 2)}" rx="{_f(w / 2)}" ry="{_f(h / 2)}" {attrs}/>',
                _svg_text(x, y + h / 2 + 4, b.text)]
    if b.kind == "action":
        return [f'<rect x="{_f(x - w / 2)}" y="{_f(y)}" width="{_f(w)}" height="{_f(h)}" {attrs}/>',
                _svg_text(x, y + h / 2 + 4, b.text)]
    if b.kind == "control":
        sym_y = y + (20.0 if b.text else h / 2 + 6)
        thick = f'fill="{fill}" stroke="{STROKE}" stroke-width="2"'
        parts = [f'<rect x="{_f(x - w / 2)}" y="{_f(y)}" width="{_f(w)}" height="{_f(h)}" {thick}/>',
                 _svg_text(x, sym_y, b.symbol, SYMBOL_SIZE, bold=True)]
        if b.text:
            parts.append(_svg_text(x, y + h - 7, b.text))
        return parts
    # decorator: a diamond at the left of its box, the name beside it
    cx = x - w / 2 + DECORATOR / 2
    d = DECORATOR / 2
    pts = f"{_f(cx)},{_f(y)} {_f(cx + d)},{_f(y + d)} {_f(cx)},{_f(y + 2 * d)} {_f(cx - d)},{_f(y + d)}"
    parts = [f'<polygon points="{pts}" {attrs}/>', _svg_text(cx, y + d + 5, b.symbol, 14, bold=True)]
    if b.text:
        parts.append(_svg_text(cx + d + 4, y + d + 4, b.text, anchor="start"))
    return parts


def _svg_text(x: float, y: float, text: str, size: int = FONT_SIZE, *, bold: bool = False,
              anchor: str = "middle") -> str:
    extra = f' font-size="{size}"' if size != FONT_SIZE else ""
    extra += ' font-weight="bold"' if bold else ""
    return f'<text x="{_f(x)}" y="{_f(y)}" text-anchor={quoteattr(anchor)}{extra} fill="#111111">{escape(text)}</text>'


def write_svg(tree: bt.Tree | bt.Node, path: str | Path) -> Path:
    Path(path).write_text(tree_svg(tree), encoding="utf-8")
    return Path(path)


# ------------------------------------------------------------------------------------------------------- PNG --
def tree_png(tree: bt.Tree | bt.Node, path: str | Path, *, scale: float = 1.5):
    """The same drawing as a PNG with Pillow (no SVG renderer needed); returns the image."""
    from PIL import Image, ImageDraw, ImageFont

    boxes, width, height = layout(tree)

    def font(size: float):
        for f in FONT_FILES:
            try:
                return ImageFont.truetype(f, max(1, int(round(size * scale))))
            except OSError:
                continue
        return ImageFont.load_default()

    small, big, mid = font(FONT_SIZE), font(SYMBOL_SIZE), font(14)
    ascii_only = not isinstance(small, ImageFont.FreeTypeFont) or "DejaVu" not in str(getattr(small, "path", ""))
    img = Image.new("RGB", (int(round(width * scale)), int(round(height * scale))), "white")
    draw = ImageDraw.Draw(img)

    def S(v: float) -> float:
        return v * scale

    def text(x: float, y: float, s: str, f, anchor: str = "mm") -> None:
        if ascii_only:
            s = s.replace("→", "->").replace("↻", "retry").replace("¬", "not").replace("∞", "inf")
        draw.text((S(x), S(y)), s, fill="#111111", font=f, anchor=anchor)

    lw = max(1, int(round(1.2 * scale)))
    for b in boxes:
        for c in b.children:
            draw.line([(S(b.x), S(_bottom(b))), (S(c.x), S(c.y))], fill=STROKE, width=lw)
    for b in boxes:
        fill, x, y, w, h = FILL[b.kind], b.x, b.y, b.w, b.h
        if b.kind == "condition":
            draw.ellipse([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE, width=lw)
            text(x, y + h / 2, b.text, small)
        elif b.kind == "action":
            draw.rectangle([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE, width=lw)
            text(x, y + h / 2, b.text, small)
        elif b.kind == "control":
            draw.rectangle([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE,
                           width=max(1, int(round(2 * scale))))
            text(x, y + (14.0 if b.text else h / 2), b.symbol, big)
            if b.text:
                text(x, y + h - 11, b.text, small)
        else:
            cx, d = x - w / 2 + DECORATOR / 2, DECORATOR / 2
            draw.polygon([(S(cx), S(y)), (S(cx + d), S(y + d)), (S(cx), S(y + 2 * d)), (S(cx - d), S(y + d))],
                         fill=fill, outline=STROKE, width=lw)
            text(cx, y + d, b.symbol, mid)
            if b.text:
                text(cx + d + 4, y + d, b.text, small, anchor="lm")
    img.save(str(path), format="PNG")
    return img
