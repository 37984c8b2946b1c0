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

import itertools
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
    or as a Condition with two different sets of ports: BT.CPP registers one
    node type per ID.  An Action's ports are the union over its leaves: each
    leaf carries the motion ports the planner computed for it, and a leaf for
    which it found no numbers has fewer of them (docs/nodes.md).
    """
    # The nodes in `model.walk`'s order, by number; the paths (as long as the
    # tree is deep) are made only for the error message.
    seen: dict[str, tuple[str, tuple[str, ...], int]] = {}
    for index, node in enumerate(m.iter_nodes(tree)):
        if not isinstance(node, m.LEAVES):
            continue
        entry = (type(node).__name__, tuple(sorted(k for k, _ in node.ports)))
        if node.id in seen and isinstance(node, m.Action) and seen[node.id][0] == entry[0]:
            kind, ports, first = seen[node.id]
            seen[node.id] = (kind, tuple(sorted(set(ports) | set(entry[1]))), first)
            continue
        if node.id in seen and seen[node.id][:2] != entry:
            kind, ports, first = seen[node.id]
            paths = [path for path, _ in itertools.islice(m.walk(tree), index + 1)]
            raise ValueError(
                f"node ID {node.id!r} is a {kind} with ports {list(ports)} at {paths[first]} "
                f"but a {entry[0]} with ports {list(entry[1])} at {paths[index]}"
            )
        seen.setdefault(node.id, (*entry, index))
    return sorted((kind, node_id, ports) for node_id, (kind, ports, _) in seen.items())


def _tag(name: str, attributes: Attributes, close: bool) -> str:
    attrs = "".join(f' {k}="{escape(v)}"' for k, v in attributes)
    return f"<{name}{attrs}{'/' if close else ''}>"


def _write_tree(
    root: m.Node, depth: int, leaf_attrs: Callable[[str, m.Leaf], Attributes] | None, out: list[str]
) -> None:
    """The elements of the tree under `root`, `depth` levels indented, with an
    explicit stack (a long plan's tree is thousands of levels deep).  Without
    `leaf_attrs` a leaf's attributes are `leaf_attributes(leaf)`, and no path is
    made: a path is as long as the node is deep."""
    # Items: (node, the parent's path, the node's suffix to it, depth), or a closing tag.
    stack: list[tuple[m.Node, str, str, int] | str] = [(root, "", m.label(root), depth)]
    with_paths = leaf_attrs is not None
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        node, parent_path, suffix, level = item
        path = parent_path + suffix if with_paths else ""
        pad = "  " * level
        if isinstance(node, m.LEAVES):
            attrs = leaf_attrs(path, node) if with_paths else leaf_attributes(node)
            out.append(pad + _tag(node.id, attrs, close=True))
            continue
        attrs = [("name", node.name)] if node.name is not None else []
        if isinstance(node, m.RetryUntilSuccessful):
            attrs.append(("num_attempts", str(node.num_attempts)))
        tag = m.type_name(node)
        out.append(pad + _tag(tag, attrs, close=False))
        stack.append(f"{pad}</{tag}>")
        if with_paths:
            kids = [(kid, path, kid_suffix, level + 1) for kid_suffix, kid in m.child_paths("", node)]
        else:
            kids = [(kid, "", "", level + 1) for kid in m.children(node)]
        stack.extend(reversed(kids))


def render(
    tree: m.Tree,
    *,
    leaf_attrs: Callable[[str, m.Leaf], Attributes] | None = None,
    with_nodes_model: bool = True,
    specs=None,
) -> str:
    """The XML of `tree`; `leaf_attrs(path, leaf)` gives each custom leaf's
    attributes (by default `leaf_attributes(leaf)`), paths as in `model.walk`.
    `specs` (`contract.node_specs(domain)`) gives each port in the
    TreeNodesModel its type and description, as BT.CPP writes them
    (`<input_port name="p" type="std::string">description</input_port>`);
    without it a port has its name only."""
    ports_of = {spec.id: {p.name: p for p in spec.ports} for spec in specs or ()}
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        _tag("root", [("BTCPP_format", "4"), ("main_tree_to_execute", tree.id)], close=False),
        "  " + _tag("BehaviorTree", [("ID", tree.id)], close=False),
    ]
    _write_tree(tree.root, 2, leaf_attrs, out)
    out.append("  </BehaviorTree>")
    if with_nodes_model:
        out.append("  <TreeNodesModel>")  # never empty: every tree has a leaf
        for kind, node_id, ports in nodes_model(tree):
            if ports:
                out.append("    " + _tag(kind, [("ID", node_id)], close=False))
                for p in ports:
                    spec = ports_of.get(node_id, {}).get(p)
                    if spec is None:
                        out.append("      " + _tag("input_port", [("name", p)], close=True))
                    else:
                        tag = _tag("input_port", [("name", p), ("type", spec.type)], close=False)
                        out.append(f"      {tag}{_text(spec.description)}</input_port>")
                out.append(f"    </{kind}>")
            else:
                out.append("    " + _tag(kind, [("ID", node_id)], close=True))
        out.append("  </TreeNodesModel>")
    out.append("</root>")
    return "\n".join(out) + "\n"


def _text(value: str) -> str:
    return value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def to_xml(tree: m.Tree, specs=None) -> str:
    """The BT.CPP v4 XML of `tree`, with its TreeNodesModel (typed and described with `specs`)."""
    return render(tree, specs=specs)
