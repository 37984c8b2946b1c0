"""BehaviorTree.CPP v4 XML out of the BT model.

    <?xml version="1.0" encoding="UTF-8"?>
    <root BTCPP_format="4" main_tree_to_execute="MainTree">
      <BehaviorTree ID="MainTree">
        <ReactiveFallback>
          <objectAtPose o="can" p="p1"/>
          ...
        </ReactiveFallback>
      </BehaviorTree>
      <TreeNodesModel>
        <Action ID="pull">
          <input_port name="o"/>
          ...
        </Action>
        <Condition ID="objectAtPose">
          ...
      </TreeNodesModel>
    </root>

Byte-stable: the same tree gives the same bytes -- 2-space indentation, '\\n'
line ends and a final newline, attributes in a fixed order (`name` first, then
the ports in the leaf's order, which is the PDDL parameters' order;
`num_attempts` after `name` on RetryUntilSuccessful), TreeNodesModel entries
sorted by kind then ID and their ports by name, no timestamps.  Attribute
values are XML-escaped (& < > " and tab, newline, carriage return as character
references, so a value survives a reader's attribute normalisation).

Custom leaves are elements named by their ID with their ports as attributes
(`<canReachObj o="can" r="fetch"/>`), which is what BT.CPP 4 expects; the
`<Condition ID="...">` form is not used.  The TreeNodesModel declares every
custom leaf once, with an `<input_port>` per port (Groot2 needs it, and C++
users register nodes against it).  A port value of the form `{key}` is a
blackboard reference to BT.CPP.

Symbolic links: BT.CPP refuses any attribute that a node does not declare as
a port ("a port with name [link] is found in the XML ... but not in the
providedPorts()"), and `_description` is not for data.  Every node accepts
`name`, with any characters in it (measured: '*', spaces, '/', '.', '&').  So a
leaf with a link is written with ``name="<ID>*<link>"`` -- the thesis marks a
linked node with '*' -- e.g. ``<pull name="pull*3" o="can" .../>``; an ID has
no '*' (see `model.is_leaf_id`), so the link is whatever follows the first
'*'.  A leaf without a link has no `name` (BT.CPP then names it by its ID).
"""

from __future__ import annotations

from collections.abc import Callable

from affpddl.bt import model as m

Attributes = list[tuple[str, str]]

_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "\t": "&#9;", "\n": "&#10;", "\r": "&#13;"}


def escape(value: str) -> str:
    """`value` as the text of a double-quoted XML attribute."""
    return "".join(_ESCAPES.get(c, c) for c in value)


def link_name(leaf: m.Leaf) -> str | None:
    """The `name` attribute that carries a leaf's link: 'ID*link', or None."""
    return None if leaf.link is None else f"{leaf.id}*{leaf.link}"


def parse_link(name: str) -> str | None:
    """The link in a leaf's `name` attribute as `link_name` writes it, or None."""
    _, star, link = name.partition("*")
    return link if star else None


def leaf_attributes(leaf: m.Leaf) -> Attributes:
    """A leaf's attributes in the emitted tree: the link's `name`, then its ports."""
    name = link_name(leaf)
    return ([("name", name)] if name is not None else []) + list(leaf.ports)


def nodes_model(tree: m.Tree) -> list[tuple[str, str, tuple[str, ...]]]:
    """The TreeNodesModel entries: (kind, ID, sorted port names), sorted.

    Raises ValueError when an ID is used both as a Condition and as an Action,
    or with two different sets of ports: BT.CPP registers one node type per ID.
    """
    seen: dict[str, tuple[str, tuple[str, ...], str]] = {}
    for path, node in m.walk(tree):
        if not isinstance(node, m.LEAVES):
            continue
        entry = (type(node).__name__, tuple(sorted(k for k, _ in node.ports)))
        if node.id in seen and seen[node.id][:2] != entry:
            kind, ports, where = seen[node.id]
            raise ValueError(
                f"node ID {node.id!r} is a {kind} with ports {list(ports)} at {where} "
                f"but a {entry[0]} with ports {list(entry[1])} at {path}"
            )
        seen.setdefault(node.id, (*entry, path))
    return sorted((kind, node_id, ports) for node_id, (kind, ports, _) in seen.items())


def _tag(name: str, attributes: Attributes, close: bool) -> str:
    attrs = "".join(f' {k}="{escape(v)}"' for k, v in attributes)
    return f"<{name}{attrs}{'/' if close else ''}>"


def _node(node: m.Node, path: str, depth: int, leaf_attrs: Callable[[str, m.Leaf], Attributes], out: list[str]):
    pad = "  " * depth
    if isinstance(node, m.LEAVES):
        out.append(pad + _tag(node.id, leaf_attrs(path, node), close=True))
        return
    attrs: Attributes = [("name", node.name)] if node.name is not None else []
    if isinstance(node, m.RetryUntilSuccessful):
        attrs.append(("num_attempts", str(node.num_attempts)))
    tag = m.type_name(node)
    out.append(pad + _tag(tag, attrs, close=False))
    for child_path, kid in m.child_paths(path, node):
        _node(kid, child_path, depth + 1, leaf_attrs, out)
    out.append(f"{pad}</{tag}>")


def render(
    tree: m.Tree,
    *,
    leaf_attrs: Callable[[str, m.Leaf], Attributes] | None = None,
    with_nodes_model: bool = True,
) -> str:
    """The XML of `tree`; `leaf_attrs(path, leaf)` gives each custom leaf's
    attributes (by default `leaf_attributes(leaf)`), paths as in `model.walk`."""
    attrs_of = leaf_attrs or (lambda _path, leaf: leaf_attributes(leaf))
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        _tag("root", [("BTCPP_format", "4"), ("main_tree_to_execute", tree.id)], close=False),
        "  " + _tag("BehaviorTree", [("ID", tree.id)], close=False),
    ]
    _node(tree.root, m.label(tree.root), 2, attrs_of, out)
    out.append("  </BehaviorTree>")
    if with_nodes_model:
        out.append("  <TreeNodesModel>")  # never empty: every tree has a leaf
        for kind, node_id, ports in nodes_model(tree):
            if ports:
                out.append("    " + _tag(kind, [("ID", node_id)], close=False))
                out.extend("      " + _tag("input_port", [("name", p)], close=True) for p in ports)
                out.append(f"    </{kind}>")
            else:
                out.append("    " + _tag(kind, [("ID", node_id)], close=True))
        out.append("  </TreeNodesModel>")
    out.append("</root>")
    return "\n".join(out) + "\n"


def to_xml(tree: m.Tree) -> str:
    """The BT.CPP v4 XML of `tree`, with its TreeNodesModel."""
    return render(tree)
