"""Pictures of behaviour trees (affpddl.bt.model): SVG text, and the same drawing as a PNG with Pillow.

The usual drawing (Colledanchise & Ögren's notation, which the thesis follows):

* Sequence "→" and Fallback "?" as boxes; the reactive ones (BT.CPP's ReactiveSequence / ReactiveFallback) carry
  the plain symbol, those with memory (BT.CPP's Sequence / Fallback, which do not re-tick finished children) the
  symbol with a star, "→*" and "?*".  A node's `name` is written under its symbol.
* Decorators as diamonds: Inverter "¬", RetryUntilSuccessful "↻ n" ("↻ ∞" for -1).
* Conditions as ellipses, actions as rectangles, labelled as `affpddl.bt.model.label` does (`id(args)*link`).
* Edges top-down from a parent's bottom to its children's tops.

* A collapsed PPA (`collapse=True`) as one rounded box: "? its postconditions" (one a line, "∧" before the
  second and later) over "⇐ its action" (and "then" the actions brought down after it), its preconditions as
  its children.
* A legend above the tree (`legend=True`, the default) explains the symbols and what a `*n` link means.

Layout, compact so that a planned tree fits a screen: a node's children are laid out left to right in their
order, but consecutive leaves stack in one column (top to bottom in their order, joined by a rail on their
left), so a PPA's preconditions take one column's width, not one leaf's width each; each composite child
gets the width of its subtree; a parent is centred over its first and last child groups.  Text widths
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
ROW_GAP = 28.0  # px from a box's bottom to its children's tops
SIBLING_GAP = 16.0
STACK_GAP = 8.0  # px between the leaves of a column
RAIL = 14.0  # px left of a column's leaves: its rail
MARGIN = 16.0
LEAF_H = 30.0
CONTROL_W, CONTROL_H, CONTROL_NAMED_H = 40.0, 30.0, 44.0
DECORATOR = 44.0  # a diamond's width and height

FILL = {"control": "#eeeeee", "decorator": "#fbf3d5", "condition": "#dcf0dc", "action": "#dbe6f8", "ppa": "#f3e6f8"}
STROKE = "#333333"
FONT_FILES = ("/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf", "DejaVuSansMono.ttf")
FONT_FILES_BOLD = ("/usr/share/fonts/truetype/dejavu/DejaVuSansMono-Bold.ttf", "DejaVuSansMono-Bold.ttf")


@dataclass
class _Box:
    node: bt.Node | None  # None: a collapsed PPA (`ppa` holds it)
    path: str
    kind: str  # control | decorator | condition | action | ppa
    symbol: str  # the big text of a control node or decorator
    text: str  # the label (leaves) or the name (composites), may be ""
    w: float
    h: float
    depth: int
    x: float = 0.0  # centre
    y: float = 0.0  # top
    children: tuple["_Box", ...] = ()
    span: float = 0.0  # the subtree's width
    height: float = 0.0  # the subtree's height, from the box's top
    lines: tuple[str, ...] = ()  # a collapsed PPA's text lines
    groups: tuple[tuple["_Box", ...], ...] = ()  # the children: a composite alone, or a column of leaves
    rail: tuple[float, float, float] | None = None  # a column's rail: x, top, bottom (set on its first leaf)


@dataclass(frozen=True)
class _PPA:
    post: tuple[tuple[bt.Node, ...], ...]  # the first's postconditions (all must hold), then each alternative's
    pre: tuple[bt.Node, ...]
    action: bt.Node
    brought_down: tuple[bt.Node, ...]
    attempts: int
    alternatives: tuple[bt.Node, ...] = ()  # the actions of the alternatives, in their rank (their pre in `pre`)


def _chain(chain: bt.Node) -> tuple[tuple[bt.Node, ...], bt.Node] | None:
    """(preconditions, action) of a PPA's chain: the action alone, or ReactiveSequence(pre..., action)."""
    if isinstance(chain, bt.Action):
        return (), chain
    if isinstance(chain, bt.Sequence) and chain.reactive and chain.children and isinstance(chain.children[-1], bt.Action):
        return tuple(chain.children[:-1]), chain.children[-1]
    return None


def _as_ppa(node: bt.Node) -> _PPA | None:
    """The PPA a node is (bt.ppa's shape: ReactiveFallback(post, [post of an alternative...], [Retry]([Sequence](
    chain, brought_down...))), a chain being ReactiveSequence(pre..., action) or the action alone, and the chains
    of the first and its alternatives a Fallback with memory), or None."""
    if not (isinstance(node, bt.Fallback) and node.reactive and len(node.children) >= 2):
        return None
    *post_nodes, chain = node.children
    post = tuple(tuple(n.children) if (isinstance(n, bt.Sequence) and n.name == "PostConditionTree") else (n,)
                 for n in post_nodes)
    if not all(isinstance(p, (bt.Condition, bt.Inverter)) for group in post for p in group):
        return None
    attempts = 1
    if isinstance(chain, bt.RetryUntilSuccessful):
        attempts, chain = chain.num_attempts, chain.child
    brought: tuple[bt.Node, ...] = ()
    if isinstance(chain, bt.Sequence) and not chain.reactive and chain.children and \
            isinstance(chain.children[0], (bt.Sequence, bt.Action)):
        chain, brought = chain.children[0], tuple(chain.children[1:])
    chains = chain.children if isinstance(chain, bt.Fallback) and not chain.reactive else (chain,)
    parsed = [_chain(c) for c in chains]
    if not parsed or any(c is None for c in parsed):
        return None
    pre = tuple(p for c in parsed for p in c[0])
    return _PPA(post, pre, parsed[0][1], brought, attempts, tuple(c[1] for c in parsed[1:]))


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


def _leaf_text(node: bt.Node) -> str:
    """A condition or an inverted condition as one line of a collapsed PPA."""
    if isinstance(node, bt.Inverter) and isinstance(node.child, bt.Condition):
        return "¬" + bt.label(node.child)
    return bt.label(node)


def _build(node: bt.Node, path: str, depth: int, collapse: bool) -> _Box:
    ppa = _as_ppa(node) if collapse else None
    if ppa is not None:  # one box: its postconditions, its action; its preconditions below it
        lines = tuple(("∧ " if k else "? " if g == 0 else "∨ ") + _leaf_text(p)
                      for g, group in enumerate(ppa.post) for k, p in enumerate(group))
        lines += ("⇐ " + bt.label(ppa.action) + (f"  ↻ {ppa.attempts}" if ppa.attempts != 1 else ""),)
        lines += tuple("else ⇐ " + bt.label(a) for a in ppa.alternatives)
        lines += tuple("then " + bt.label(a) for a in ppa.brought_down)
        w = max(len(line) for line in lines) * CHAR_W + 18.0
        box = _Box(None, path, "ppa", "", node.name or "", w, 8.0 + 16.0 * len(lines), depth, lines=lines)
        kids = [(f"{path}/pre{i}", kid) for i, kid in enumerate(ppa.pre)]
    else:
        kind, symbol, text = _describe(node)
        tw = len(text) * CHAR_W
        if kind in ("condition", "action"):
            w, h = max(56.0, tw + (34.0 if kind == "condition" else 18.0)), LEAF_H
        elif kind == "control":
            w, h = max(CONTROL_W, tw + 14.0), (CONTROL_NAMED_H if text else CONTROL_H)
        else:
            w = h = DECORATOR
            if text:  # a named decorator: the name sits beside the diamond
                w = DECORATOR + 8.0 + tw
        box = _Box(node, path, kind, symbol, text, w, h, depth)
        kids = list(bt.child_paths(path, node))
    box.children = tuple(_build(kid, kid_path, depth + 1, collapse) for kid_path, kid in kids)
    # consecutive leaves (and inverted leaves, drawn as one) stack in a column; composites stand alone
    groups: list[list[_Box]] = []
    for c in box.children:
        if c.kind in ("condition", "action") and groups and groups[-1][0].kind in ("condition", "action"):
            groups[-1].append(c)
        else:
            groups.append([c])
    box.groups = tuple(tuple(g) for g in groups)
    widths = [_group_width(g) for g in box.groups]
    kids_w = sum(widths) + SIBLING_GAP * max(0, len(widths) - 1)
    box.span = max(box.w, kids_w)
    below = max((_group_height(g) for g in box.groups), default=0.0)
    box.height = box.h + (ROW_GAP + below if box.groups else 0.0)
    return box


def _group_width(group: tuple[_Box, ...]) -> float:
    if len(group) == 1:
        return group[0].span
    return RAIL + max(b.w for b in group)


def _group_height(group: tuple[_Box, ...]) -> float:
    if len(group) == 1:
        return group[0].height
    return sum(b.h for b in group) + STACK_GAP * (len(group) - 1)


def _place(box: _Box, left: float, top: float) -> None:
    box.y = top
    if not box.groups:
        box.x = left + box.span / 2
        return
    widths = [_group_width(g) for g in box.groups]
    kids = sum(widths) + SIBLING_GAP * (len(widths) - 1)
    cursor = left + (box.span - kids) / 2
    row = top + box.h + ROW_GAP
    for group, w in zip(box.groups, widths):
        if len(group) == 1:
            _place(group[0], cursor, row)
        else:
            y = row
            for leaf in group:
                leaf.y, leaf.x = y, cursor + RAIL + leaf.w / 2
                y += leaf.h + STACK_GAP
            group[0].rail = (cursor + RAIL / 2, row - ROW_GAP / 2, group[-1].y + group[-1].h / 2)
        cursor += w + SIBLING_GAP
    firsts = [g[0].x if len(g) == 1 else g[0].rail[0] for g in box.groups]
    centre = (firsts[0] + firsts[-1]) / 2
    box.x = min(max(centre, left + box.w / 2), left + box.span - box.w / 2)


def _boxes(root: _Box) -> list[_Box]:
    out, stack = [], [root]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(b.children))
    return out


def _edges(b: _Box) -> list[tuple[float, float, float, float]]:
    """The lines from a box to its children: to a composite's top; to a column's rail, along it, and into
    each of its leaves."""
    out = []
    for group in b.groups:
        if len(group) == 1:
            out.append((b.x, b.y + b.h, group[0].x, group[0].y))
            continue
        x, top, bottom = group[0].rail
        out.append((b.x, b.y + b.h, x, top))
        out.append((x, top, x, bottom))
        out.extend((x, leaf.y + leaf.h / 2, leaf.x - leaf.w / 2, leaf.y + leaf.h / 2) for leaf in group)
    return out


LEGEND = (
    ("control", "→", "reactive sequence: every child from the first at each tick"),
    ("control", "→*", "sequence with memory: resumes at the running child"),
    ("control", "?", "reactive fallback: the first child that succeeds"),
    ("control", "?*", "fallback with memory: a running child is not re-checked"),
    ("decorator", "¬", "inverter;  ↻ n: retry up to n attempts"),
    ("condition", "", "condition (checked)"),
    ("action", "", "action (run)"),
    ("ppa", "", "a PPA collapsed: ? its postconditions  ⇐ its action"),
    ("note", "", "    (∨ an alternative's postconditions, else ⇐ the alternative's action)"),
    ("note", "", "*n: the node stands for the node n it links to (a dependent sibling"),
    ("note", "", "    kept as a postcondition, or an action brought down after another)"),
)
LEGEND_ROW = 22.0


def _legend_size(collapse: bool) -> tuple[float, float]:
    rows = [r for r in LEGEND if collapse or r[0] != "ppa"]
    return 60.0 + max(len(r[2]) for r in rows) * CHAR_W + 16.0, 26.0 + LEGEND_ROW * len(rows)


def layout(tree: bt.Tree | bt.Node, *, collapse: bool = False, legend: bool = False
           ) -> tuple[list[_Box], float, float]:
    """Every node's box (depth first, parents first), and the picture's width and height (with the legend
    above the tree when asked)."""
    root_node = tree.root if isinstance(tree, bt.Tree) else tree
    root = _build(root_node, bt.label(root_node), 0, collapse)
    lw, lh = _legend_size(collapse) if legend else (0.0, 0.0)
    _place(root, MARGIN, MARGIN + (lh + MARGIN if legend else 0.0))
    boxes = _boxes(root)
    width = max(root.span, lw) + 2 * MARGIN
    height = max(b.y + b.h for b in boxes) + MARGIN
    return boxes, width, height


def _f(v: float) -> str:
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


# ------------------------------------------------------------------------------------------------------- SVG --
def tree_svg(tree: bt.Tree | bt.Node, *, collapse: bool = False, legend: bool = True) -> str:
    """The tree as an SVG document (a str; byte-stable); `collapse`: each PPA one box; `legend`: the key to
    the symbols above the tree."""
    boxes, width, height = layout(tree, collapse=collapse, legend=legend)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" height="{_f(height)}" '
        f'viewBox="0 0 {_f(width)} {_f(height)}" font-family="DejaVu Sans Mono, Menlo, Consolas, monospace" '
        f'font-size="{FONT_SIZE}">',
        f'<rect x="0" y="0" width="{_f(width)}" height="{_f(height)}" fill="#ffffff"/>',
    ]
    if legend:
        out.append('<g class="legend">')
        out.extend(_svg_legend(collapse))
        out.append("</g>")
    out.append(f'<g stroke="{STROKE}" stroke-width="1.2" fill="none">')
    for b in boxes:
        for x1, y1, x2, y2 in _edges(b):
            out.append(f'<line x1="{_f(x1)}" y1="{_f(y1)}" x2="{_f(x2)}" y2="{_f(y2)}"/>')
    out.append("</g>")
    for b in boxes:
        out.append(f'<g class="{b.kind}"><title>{escape(b.path)}</title>')
        out.extend(_svg_node(b))
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _legend_items(collapse: bool) -> list[tuple[_Box, str]]:
    """The legend's rows as boxes drawn like the tree's (at their places) and their explanations."""
    items = []
    y = MARGIN + 24.0
    for kind, symbol, text in LEGEND:
        if kind == "ppa" and not collapse:
            continue
        if kind == "note":
            b = _Box(None, "", "note", "", "", 0.0, 0.0, 0, x=MARGIN + 24.0, y=y)
        elif kind == "decorator":
            b = _Box(None, "", kind, symbol, "", 22.0, 22.0, 0, x=MARGIN + 24.0, y=y - 2)
        else:
            b = _Box(None, "", kind, symbol, "c" if kind == "condition" else ("a" if kind == "action" else ""),
                     36.0, 18.0, 0, x=MARGIN + 24.0, y=y, lines=("? ⇐",) if kind == "ppa" else ())
        items.append((b, text))
        y += LEGEND_ROW
    return items


def _svg_legend(collapse: bool) -> list[str]:
    w, h = _legend_size(collapse)
    out = [f'<rect x="{_f(MARGIN)}" y="{_f(MARGIN)}" width="{_f(w)}" height="{_f(h)}" fill="#fafafa" '
           f'stroke="#999999" stroke-width="1"/>',
           _svg_text(MARGIN + 8, MARGIN + 15, "Legend", anchor="start", bold=True)]
    for b, text in _legend_items(collapse):
        if b.kind == "control":
            out.append(f'<rect x="{_f(b.x - b.w / 2)}" y="{_f(b.y)}" width="{_f(b.w)}" height="{_f(b.h)}" '
                       f'fill="{FILL[b.kind]}" stroke="{STROKE}" stroke-width="1.5"/>')
            out.append(_svg_text(b.x, b.y + 14, b.symbol, 14, bold=True))
        elif b.kind != "note":
            out.extend(_svg_node(b))
        out.append(_svg_text(MARGIN + 50, b.y + 13, text, anchor="start"))
    return out


def _svg_node(b: _Box) -> list[str]:
    fill, x, y, w, h = FILL.get(b.kind, "#ffffff"), b.x, b.y, b.w, b.h
    attrs = f'fill="{fill}" stroke="{STROKE}" stroke-width="1.2"'
    if b.kind == "condition":
        return [f'<ellipse cx="{_f(x)}" cy="{_f(y + h / 2)}" rx="{_f(w / 2)}" ry="{_f(h / 2)}" {attrs}/>',
                _svg_text(x, y + h / 2 + 4, b.text)]
    if b.kind == "action":
        return [f'<rect x="{_f(x - w / 2)}" y="{_f(y)}" width="{_f(w)}" height="{_f(h)}" {attrs}/>',
                _svg_text(x, y + h / 2 + 4, b.text)]
    if b.kind == "ppa":
        parts = [f'<rect x="{_f(x - w / 2)}" y="{_f(y)}" width="{_f(w)}" height="{_f(h)}" rx="6" {attrs}/>']
        for k, line in enumerate(b.lines):
            parts.append(_svg_text(x - w / 2 + 9, y + 16 + 16 * k, line, anchor="start"))
        return parts
    if b.kind == "control":
        sym_y = y + (20.0 if b.text else h / 2 + 6)
        thick = f'fill="{fill}" stroke="{STROKE}" stroke-width="2"'
        parts = [f'<rect x="{_f(x - w / 2)}" y="{_f(y)}" width="{_f(w)}" height="{_f(h)}" {thick}/>',
                 _svg_text(x, sym_y, b.symbol, SYMBOL_SIZE, bold=True)]
        if b.text:
            parts.append(_svg_text(x, y + h - 7, b.text))
        return parts
    # decorator: a diamond at the left of its box, the name beside it
    size = min(w, h) if b.node is None else DECORATOR
    cx = x - w / 2 + size / 2
    d = size / 2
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


def write_svg(tree: bt.Tree | bt.Node, path: str | Path, **kw) -> Path:
    Path(path).write_text(tree_svg(tree, **kw), encoding="utf-8")
    return Path(path)


# ------------------------------------------------------------------------------------------------------- PNG --
def tree_png(tree: bt.Tree | bt.Node, path: str | Path, *, scale: float = 1.0, collapse: bool = False,
             legend: bool = True):
    """The same drawing as a PNG with Pillow (no SVG renderer needed); returns the image."""
    from PIL import Image, ImageDraw, ImageFont

    boxes, width, height = layout(tree, collapse=collapse, legend=legend)

    def font(size: float, bold: bool = False):
        for f in (FONT_FILES_BOLD if bold else ()) + FONT_FILES:
            try:
                return ImageFont.truetype(f, max(1, int(round(size * scale))))
            except OSError:
                continue
        return ImageFont.load_default()

    small, big, mid, heading = font(FONT_SIZE), font(SYMBOL_SIZE, True), font(14, True), font(FONT_SIZE, True)
    ascii_only = not isinstance(small, ImageFont.FreeTypeFont) or "DejaVu" not in str(getattr(small, "path", ""))
    img = Image.new("RGB", (int(round(width * scale)), int(round(height * scale))), "white")
    draw = ImageDraw.Draw(img)

    def S(v: float) -> float:
        return v * scale

    def text(x: float, y: float, s: str, f, anchor: str = "mm") -> None:
        if ascii_only:
            s = (s.replace("→", "->").replace("↻", "retry").replace("¬", "not").replace("∞", "inf")
                 .replace("⇐", "<=").replace("∧", "and"))
        draw.text((S(x), S(y)), s, fill="#111111", font=f, anchor=anchor)

    lw = max(1, int(round(1.2 * scale)))

    def node(b: _Box) -> None:
        fill, x, y, w, h = FILL.get(b.kind, "#ffffff"), b.x, b.y, b.w, b.h
        if b.kind == "condition":
            draw.ellipse([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE, width=lw)
            text(x, y + h / 2, b.text, small)
        elif b.kind == "action":
            draw.rectangle([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE, width=lw)
            text(x, y + h / 2, b.text, small)
        elif b.kind == "ppa":
            draw.rounded_rectangle([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], radius=S(6), fill=fill,
                                   outline=STROKE, width=lw)
            for k, line in enumerate(b.lines):
                text(x - w / 2 + 9, y + 12 + 16 * k, line, small, anchor="lm")
        elif b.kind == "control":
            draw.rectangle([S(x - w / 2), S(y), S(x + w / 2), S(y + h)], fill=fill, outline=STROKE,
                           width=max(1, int(round(2 * scale))))
            if b.node is None:  # a legend sample
                text(x, y + h / 2, b.symbol, mid)
            else:
                text(x, y + (14.0 if b.text else h / 2), b.symbol, big)
            if b.text:
                text(x, y + h - 11, b.text, small)
        elif b.kind == "decorator":
            size = min(w, h) if b.node is None else DECORATOR
            cx, d = x - w / 2 + size / 2, size / 2
            draw.polygon([(S(cx), S(y)), (S(cx + d), S(y + d)), (S(cx), S(y + 2 * d)), (S(cx - d), S(y + d))],
                         fill=fill, outline=STROKE, width=lw)
            text(cx, y + d, b.symbol, mid)
            if b.text:
                text(cx + d + 4, y + d, b.text, small, anchor="lm")

    if legend:
        w, h = _legend_size(collapse)
        draw.rectangle([S(MARGIN), S(MARGIN), S(MARGIN + w), S(MARGIN + h)], fill="#fafafa", outline="#999999",
                       width=1)
        text(MARGIN + 8, MARGIN + 11, "Legend", heading, anchor="lm")
        for b, explanation in _legend_items(collapse):
            if b.kind != "note":
                node(b)
            text(MARGIN + 50, b.y + 9, explanation, small, anchor="lm")
    for b in boxes:
        for x1, y1, x2, y2 in _edges(b):
            draw.line([(S(x1), S(y1)), (S(x2), S(y2))], fill=STROKE, width=lw)
    for b in boxes:
        node(b)
    img.save(str(path), format="PNG")
    return img
