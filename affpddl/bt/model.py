"""The behaviour-tree model: what the planner builds and `xml.py` writes.

Frozen dataclasses, one per node type that BehaviorTree.CPP 4 offers and the
planner needs.  Every flag is explicit (`Sequence(children, reactive=True)`),
after py_trees' `Sequence(name, memory)`: a reader of a tree never has to know
a default to know how it ticks.

Leaves
    `Condition(id, ports, link)` and `Action(id, ports, link)`.  `id` is the
    BT.CPP node ID (the element name in the XML), `ports` the arguments as
    (port name, value) pairs in the order of the PDDL parameters.  `link` is a
    symbolic link id (thesis §6): a postcondition of a lower-level PPA, or an
    action brought down below another, stands for its counterpart in the upper
    level; two leaves with the same `link` are the same condition or action.
    A negated condition is `Inverter(Condition(...))`.

Composites
    `Sequence(children, reactive)`, `Fallback(children, reactive)` and the
    decorators `RetryUntilSuccessful(child, num_attempts)` and
    `Inverter(child)`.  `reactive=True` is BT.CPP's ReactiveSequence /
    ReactiveFallback, `reactive=False` its Sequence / Fallback (which remember
    the running child).  Each may carry a `name`, written as the XML `name`
    attribute.

Why `ppa()` builds the shape it builds (BT.CPP 4.8.2 semantics, measured
through behaviortreepy; see notes/btcpp.md and tests/test_bt_btcpp.py):

* The postconditions sit under a **ReactiveFallback**: it ticks them first at
  every tick, so a PPA whose postcondition already holds costs nothing, and
  one whose postcondition becomes true while its action runs halts that action
  (ReactiveFallback halts its running child when an earlier child succeeds).
  That is PA-BT's and BT.CPP's own backchaining shape.
* Several postconditions (the thesis's "PostConditionTree", Algorithm 2
  lines 27-30, the dependent siblings of the failed condition) are a plain
  **Sequence** named ``PostConditionTree``: its children are conditions, which
  never return RUNNING, so memory never comes into play and a Sequence is the
  simplest node that says "all of these".
* The preconditions and the action are a **ReactiveSequence**: the
  preconditions are re-checked at every tick while the action runs, and a
  precondition that becomes false halts the action.  ReactiveSequence halts
  every other child when one returns RUNNING, and re-ticks every child before
  the running one from scratch.  So the action must be its **last** child:
  a second asynchronous child after it would, at the next tick, restart the
  first action (which the halting reset to IDLE) and halt the second one, for
  ever (measured: the pair alternates start/halt and the tree never ends).
* Hence the one variant of the shape: when actions are brought down after the
  action (Algorithm 2 line 38, "chained" after it), the PPA is

      Sequence(ReactiveFallback(post, ReactiveSequence(pre..., action)),
               Fallback(post, brought_down...))

  a Sequence **with memory** whose second child runs the brought-down actions
  only when the postconditions do not hold after the action.  The action's
  preconditions and the postconditions are watched while the action runs
  (PA-BT: post true halts it, a precondition false halts it), not afterwards:
  an action may well falsify its own preconditions (Augment grasps a tool: the
  hand is no longer empty).  When the postconditions hold after the action --
  the planner predicted they would -- nothing is brought down at run time: the
  upper level goes on to the linked counterpart, guarded by its own
  preconditions.  When they do not hold (the grasp turned out otherwise), the
  brought-down action runs, and the non-reactive Fallback and the memory keep
  it running to its end: no postcondition turning true halts it.
* Why not ``ReactiveFallback(post, Sequence(ReactiveSequence(pre..., action),
  brought_down...))``, the shape written before: with asynchronous leaves the
  brought-down action started in the tick its predecessor finished, before the
  postconditions were checked again; at the next tick they held, the
  ReactiveFallback halted it, and its linked counterpart in the upper level
  started the same motion again (start, halt, start -- measured in BT.CPP with
  StatefulActionNodes, tests/test_async_leaves.py).  A robot would cancel a
  motion and send it again.
* Alternatives the search found for the same condition (another tool,
  another stroke), in the order it ranked them, are the chains of one
  **Fallback with memory** after the postconditions:

      ReactiveFallback(post, post_2..., Fallback(ReactiveSequence(pre..., action),
                                                 ReactiveSequence(pre_2..., action_2), ...))

  (`post_2` an alternative's postconditions where they differ from the
  first's: the condition is done when any alternative's are).  When the first
  chain fails -- a precondition false, its action FAILURE -- the Fallback
  ticks the next at once; the memory keeps it on the running chain at the
  next ticks (a ReactiveFallback would tick the failed chain again first and
  start its action anew).  The postconditions, conditions only, are re-checked
  at every tick as before, so a postcondition that becomes true still halts
  the running chain and nothing else does.  Brought-down actions follow as
  above (every alternative brings down the same ones).
* Retries (another grasp: the thesis's "retry all the
  actions of a sequence until the final action returns a success") are
  `RetryUntilSuccessful` around that Sequence (``attempts`` > 1): a failure of
  the brought-down action restarts it from the action, whose postconditions
  and preconditions are checked again.

Names (`port_names`, `leaf_ids`) turn PDDL names into names that BT.CPP 4 and
Groot2 accept; the rules are in their docstrings.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from collections.abc import Sequence as Seq
from dataclasses import dataclass

# --------------------------------------------------------------------------- names

#: Every node ID that BehaviorTree.CPP 4.8.2 registers by itself (measured: each
#: of these, and no other name tried, is refused by `register_simple_action` in
#: behaviortreepy 0.1.4 with "ID [...] already registered").
BUILTIN_NODE_IDS = frozenset(
    {
        "AlwaysFailure", "AlwaysSuccess", "AsyncFallback", "AsyncSequence", "Delay", "Fallback",
        "ForceFailure", "ForceSuccess", "IfThenElse", "Inverter", "KeepRunningUntilFailure",
        "LoopBool", "LoopDouble", "LoopInt", "LoopString", "Parallel", "ParallelAll", "Precondition",
        "ReactiveFallback", "ReactiveSequence", "Repeat", "RetryUntilSuccessful", "RunOnce", "Script",
        "ScriptCondition", "Sequence", "SequenceWithMemory", "SetBlackboard", "SkipUnlessUpdated",
        "Sleep", "SubTree", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "Timeout",
        "UnsetBlackboard", "WaitValueUpdate", "WasEntryUpdated", "WhileDoElse",
    }
)  # fmt: skip

#: Element names that BT.CPP's XML reader treats as structure, not as a node ID
#: (measured: `<Action name="x"/>` is refused with "The tag <Action> must have
#: the attribute [ID]", `<BehaviorTree/>` as a leaf with "must have exactly 1
#: child"); `root`, `TreeNodesModel`, `include` and the port tags load as leaves
#: but would confuse every other reader of the file.
XML_TAGS = frozenset(
    {
        "root", "BehaviorTree", "TreeNodesModel", "include", "Action", "Condition", "Control",
        "Decorator", "SubTree", "input_port", "output_port", "inout_port",
    }
)  # fmt: skip

#: A leaf ID may not be any of these.
RESERVED_IDS = BUILTIN_NODE_IDS | XML_TAGS

#: Attribute names that BT.CPP reserves on every node (`IsReservedAttribute`).
RESERVED_PORT_NAMES = frozenset(
    {"name", "ID", "_autoremap", "_failureIf", "_successIf", "_skipIf", "_while",
     "_onSuccess", "_onFailure", "_onHalted", "_post", "_description"}
)  # fmt: skip

_PORT_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_ID_RE = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")


def is_port_name(name: str) -> bool:
    """True when BT.CPP 4 and Groot2 accept `name` as a port: an ASCII letter
    first, then letters, digits and '_' (no '.', which Groot2 refuses), and not
    'name' or 'ID'."""
    return bool(_PORT_RE.match(name)) and name not in RESERVED_PORT_NAMES


def is_leaf_id(name: str) -> bool:
    """True when `name` can be a custom leaf's ID: an ASCII letter first, then
    letters, digits, '_' and '-' (BT.CPP accepts '-': `<pick-up/>` loads), and
    none of `RESERVED_IDS`."""
    return bool(_ID_RE.match(name)) and name not in RESERVED_IDS


def _unique(base: str, taken: set[str]) -> str:
    """`base`, or the first of base_2, base_3, ... not in `taken`."""
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    return name


def port_names(params: Seq[str]) -> list[str]:
    """The port names for PDDL parameters, in their order.

    The rule: drop the leading '?'; every character outside [A-Za-z0-9_]
    becomes '_'; a name that then does not start with an ASCII letter (a digit,
    '_', or empty) or is reserved by BT.CPP ('name', 'ID', ...) gets the prefix
    'p_'; a name already given to an earlier parameter gets _2, _3, ... (the
    first free one).  So `?obj` -> `obj`, `?name` -> `p_name`, `?_x` -> `p__x`,
    `?a.b` -> `a_b`, and `?a-b ?a_b` -> `a_b a_b_2`.
    """
    out: list[str] = []
    taken: set[str] = set()
    for param in params:
        name = re.sub(r"[^A-Za-z0-9_]", "_", param.removeprefix("?"))
        if not is_port_name(name):
            name = "p_" + name
        name = _unique(name, taken)
        taken.add(name)
        out.append(name)
    return out


def _id_base(name: str) -> str:
    base = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    return base if re.match(r"[A-Za-z]", base) else "n_" + base


def leaf_ids(predicates: Iterable[str], actions: Iterable[str]) -> tuple[dict[str, str], dict[str, str]]:
    """The node IDs for a domain's predicates (Condition leaves) and actions
    (Action leaves): two maps, PDDL name -> ID.

    The rule, deterministic whatever the order of the inputs: names are taken
    in sorted order, predicates first, then actions.  Every character outside
    [A-Za-z0-9_-] becomes '_' and a name not starting with an ASCII letter gets
    the prefix 'n_'.  A name that is then one of BT.CPP's own node IDs or XML
    tags (`RESERVED_IDS`: Sequence, Delay, Action, ...), or that an earlier
    leaf already has -- an action named like a predicate -- gets the suffix
    '_condition' or '_action' after its kind; if that too is taken, _2, _3, ...
    So the predicate `Sequence` is `Sequence_condition`, and an action `at`
    beside a predicate `at` is `at_action` while the predicate keeps `at`.
    """
    taken: set[str] = set(RESERVED_IDS)
    result: tuple[dict[str, str], dict[str, str]] = ({}, {})
    for names, kind, out in ((predicates, "condition", result[0]), (actions, "action", result[1])):
        for name in sorted(set(names)):
            leaf = _id_base(name)
            if leaf in taken:
                leaf = _unique(f"{leaf}_{kind}", taken)
            taken.add(leaf)
            out[name] = leaf
    return result


# --------------------------------------------------------------------------- nodes

# The composites compare, hash and print without recursion (their dataclass
# methods would recurse once per level and fail on a tree a few hundred PPAs
# deep): the same results as the generated methods, with an explicit stack.


def _fields(node: Node) -> tuple:
    """The fields of a composite other than its children."""
    if isinstance(node, (Sequence, Fallback)):
        return (node.reactive, node.name)
    if isinstance(node, RetryUntilSuccessful):
        return (node.num_attempts, node.name)
    return (node.name,)


def _is_composite(node: object) -> bool:
    return isinstance(node, (Sequence, Fallback, RetryUntilSuccessful, Inverter))


def _node_eq(self: Node, other: object) -> bool:
    if other.__class__ is not self.__class__:
        return NotImplemented
    stack: list[tuple[object, object]] = [(self, other)]
    while stack:
        a, b = stack.pop()
        if a is b:
            continue
        if a.__class__ is not b.__class__:
            return False
        if not _is_composite(a):
            if a != b:
                return False
            continue
        kids_a, kids_b = children(a), children(b)
        if _fields(a) != _fields(b) or len(kids_a) != len(kids_b):
            return False
        stack.extend(zip(kids_a, kids_b))
    return True


def _node_hash(self: Node) -> int:
    hashes: dict[int, int] = {}  # id(composite) -> its hash, for this call
    stack: list[tuple[Node, bool]] = [(self, False)]
    while stack:
        node, ready = stack.pop()
        if id(node) in hashes:
            continue
        kids = children(node)
        if not ready:
            stack.append((node, True))
            stack.extend((k, False) for k in kids if _is_composite(k))
            continue
        kid_hashes = tuple(hashes[id(k)] if _is_composite(k) else hash(k) for k in kids)
        hashes[id(node)] = hash((type(node).__name__, _fields(node), kid_hashes))
    return hashes[id(self)]


def _node_repr(self: Node) -> str:
    """What the dataclass `__repr__` gives, e.g.
    ``Inverter(child=Condition(id='c', ports=(), link=None), name=None)``."""
    out: list[str] = []
    stack: list[tuple[bool, object]] = [(False, self)]  # (is text, text or node)
    while stack:
        is_text, item = stack.pop()
        if is_text:
            out.append(item)
            continue
        if not _is_composite(item):
            out.append(repr(item))
            continue
        name = type(item).__qualname__
        parts: list[tuple[bool, object]]
        if isinstance(item, (Sequence, Fallback)):
            parts = [(True, f"{name}(children=(")]
            for i, kid in enumerate(item.children):
                if i:
                    parts.append((True, ", "))
                parts.append((False, kid))
            if len(item.children) == 1:
                parts.append((True, ","))
            parts.append((True, f"), reactive={item.reactive!r}, name={item.name!r})"))
        elif isinstance(item, RetryUntilSuccessful):
            parts = [(True, f"{name}(child="), (False, item.child),
                     (True, f", num_attempts={item.num_attempts!r}, name={item.name!r})")]
        else:
            parts = [(True, f"{name}(child="), (False, item.child), (True, f", name={item.name!r})")]
        stack.extend(reversed(parts))
    return "".join(out)


def _check_leaf(node: Condition | Action) -> None:
    if not is_leaf_id(node.id):
        raise ValueError(f"{type(node).__name__} ID {node.id!r} is not a valid custom node ID (see leaf_ids)")
    object.__setattr__(node, "ports", tuple((str(k), str(v)) for k, v in node.ports))
    names = [k for k, _ in node.ports]
    for k in names:
        if not is_port_name(k):
            raise ValueError(f"{node.id}: {k!r} is not a valid BT.CPP port name (see port_names)")
    if len(set(names)) != len(names):
        raise ValueError(f"{node.id}: duplicate port names {names}")
    if node.link is not None and not node.link:
        raise ValueError(f"{node.id}: an empty link id")


@dataclass(frozen=True, slots=True)
class Condition:
    id: str
    ports: tuple[tuple[str, str], ...] = ()
    link: str | None = None

    def __post_init__(self) -> None:
        _check_leaf(self)


@dataclass(frozen=True, slots=True)
class Action:
    id: str
    ports: tuple[tuple[str, str], ...] = ()
    link: str | None = None

    def __post_init__(self) -> None:
        _check_leaf(self)


def _check_children(node: Sequence | Fallback) -> None:
    object.__setattr__(node, "children", tuple(node.children))
    if not node.children:
        # BT.CPP: "The node 'Sequence' must have 1 or more children".
        raise ValueError(f"{type(node).__name__} needs at least one child")


@dataclass(frozen=True, slots=True)
class Sequence:
    children: tuple[Node, ...]
    reactive: bool
    name: str | None = None

    def __post_init__(self) -> None:
        _check_children(self)

    __eq__ = _node_eq
    __hash__ = _node_hash
    __repr__ = _node_repr


@dataclass(frozen=True, slots=True)
class Fallback:
    children: tuple[Node, ...]
    reactive: bool
    name: str | None = None

    def __post_init__(self) -> None:
        _check_children(self)

    __eq__ = _node_eq
    __hash__ = _node_hash
    __repr__ = _node_repr


@dataclass(frozen=True, slots=True)
class RetryUntilSuccessful:
    child: Node
    num_attempts: int  # -1: retry for ever (BT.CPP's convention)
    name: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.num_attempts, int) or not (self.num_attempts >= 1 or self.num_attempts == -1):
            raise ValueError(f"num_attempts must be >= 1 or -1, not {self.num_attempts!r}")

    __eq__ = _node_eq
    __hash__ = _node_hash
    __repr__ = _node_repr


@dataclass(frozen=True, slots=True)
class Inverter:
    child: Node
    name: str | None = None

    __eq__ = _node_eq
    __hash__ = _node_hash
    __repr__ = _node_repr


Leaf = Condition | Action
Node = Condition | Action | Sequence | Fallback | RetryUntilSuccessful | Inverter
LEAVES = (Condition, Action)


@dataclass(frozen=True, slots=True)
class Tree:
    root: Node
    id: str = "MainTree"

    def __post_init__(self) -> None:
        # Newer BT.CPP refuses "root"/"Root" as a tree ID; keep to the ID rule.
        if not _ID_RE.match(self.id) or self.id.lower() == "root":
            raise ValueError(f"tree ID {self.id!r} is not a valid BehaviorTree ID")


def children(node: Node) -> tuple[Node, ...]:
    if isinstance(node, (Sequence, Fallback)):
        return node.children
    if isinstance(node, (RetryUntilSuccessful, Inverter)):
        return (node.child,)
    return ()


def type_name(node: Node) -> str:
    """The BT.CPP node type: ReactiveSequence, Fallback, pull, ..."""
    if isinstance(node, LEAVES):
        return node.id
    if isinstance(node, (Sequence, Fallback)):
        return ("Reactive" if node.reactive else "") + type(node).__name__
    return type(node).__name__


def label(node: Node) -> str:
    """How a node is shown in paths and pictures: a leaf as `id(v1,v2)` with
    `*link` when it has one, a composite by its name or else its type."""
    if isinstance(node, LEAVES):
        text = f"{node.id}({','.join(v for _, v in node.ports)})"
        return text + (f"*{node.link}" if node.link is not None else "")
    return node.name if node.name is not None else type_name(node)


def walk(tree: Tree | Node) -> Iterator[tuple[str, Node]]:
    """Every node with its path, depth first, parents before children.

    A path is the labels from the root down joined by '/'; a label that occurs
    more than once among siblings gets the child's index, `[i]`, so every node
    of a tree has a path of its own (the same leaf may appear in several places).
    """
    root = tree.root if isinstance(tree, Tree) else tree
    stack = [(label(root), root)]
    while stack:
        path, node = stack.pop()
        yield path, node
        stack.extend(reversed(child_paths(path, node)))


def iter_nodes(tree: Tree | Node) -> Iterator[Node]:
    """Every node in `walk`'s order, without the paths.

    A path is as long as the node is deep, so the paths of a tree thousands of
    levels deep (a long plan's chain of PPAs) take time and memory that grow
    with the square of the depth; what does not need them walks with this."""
    stack = [tree.root if isinstance(tree, Tree) else tree]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


def child_paths(path: str, node: Node) -> list[tuple[str, Node]]:
    """The children of the node at `path`, each with its own path (see `walk`)."""
    kids = children(node)
    labels = [label(k) for k in kids]
    return [
        (f"{path}/{lab}" + (f"[{i}]" if labels.count(lab) > 1 else ""), kid)
        for i, (lab, kid) in enumerate(zip(labels, kids))
    ]


# --------------------------------------------------------------------------- PPA


def ppa(
    postconditions: Seq[Node],
    preconditions: Seq[Node],
    action: Node,
    *,
    brought_down: Seq[Node] = (),
    attempts: int = 1,
    name: str | None = None,
    alternatives: Seq[tuple[Seq[Node], Seq[Node], Node]] = (),
) -> Node:
    """A Postcondition-Precondition-Action tree (PA-BT, thesis §6, Algorithm 2):

        ReactiveFallback(post, ReactiveSequence(pre..., action))

    where `post` is the one postcondition or, for several, a
    Sequence named PostConditionTree; without preconditions the action stands
    alone in the ReactiveSequence's place.  With actions brought down after the
    action, the PPA is instead

        Sequence(ReactiveFallback(post, ReactiveSequence(pre..., action)),
                 Fallback(post, brought_down...))

    (one brought-down action stands alone, several are a Sequence), and with
    `attempts` > 1 (alternatives) that Sequence, or the ReactiveSequence when
    nothing is brought down, is wrapped in RetryUntilSuccessful(num_attempts=
    attempts).  `alternatives`, each (postconditions, preconditions, action),
    are the next actions for the same condition in their rank: their chains
    follow the first's in a Fallback with memory, their postconditions (where
    not the same as an earlier one's) follow the first's.  The module
    docstring gives the reasons.  `name` names the outermost node.
    """

    def post_of(conditions: Seq[Node]) -> Node:
        post = list(conditions)
        if not post:
            raise ValueError("a PPA needs at least one postcondition")
        return post[0] if len(post) == 1 else Sequence(post, reactive=False, name="PostConditionTree")

    def chain_of(pre: Seq[Node], act: Node) -> Node:
        return Sequence([*pre, act], reactive=True) if pre else act

    def unlinked(node: Node) -> list:  # the same conditions, whatever their links
        return [(type(n).__name__, getattr(n, "id", None), getattr(n, "ports", None)) for n in iter_nodes(node)]

    posts = [post_of(postconditions)]
    chain: Node = chain_of(preconditions, action)
    if alternatives:
        chains = [chain]
        for alt_post, alt_pre, alt_action in alternatives:
            node = post_of(alt_post)
            if all(unlinked(node) != unlinked(p) for p in posts):
                posts.append(node)
            chains.append(chain_of(alt_pre, alt_action))
        chain = Fallback(chains, reactive=False)
    if not brought_down:
        if attempts != 1:
            chain = RetryUntilSuccessful(chain, attempts)
        return Fallback([*posts, chain], reactive=True, name=name)
    later = brought_down[0] if len(brought_down) == 1 else Sequence(list(brought_down), reactive=False)
    parts = [Fallback([*posts, chain], reactive=True), Fallback([*posts, later], reactive=False)]
    if attempts != 1:
        return RetryUntilSuccessful(Sequence(parts, reactive=False), attempts, name=name)
    return Sequence(parts, reactive=False, name=name)


def map_leaves(tree: Tree, fn) -> Tree:
    """The tree with each leaf replaced by `fn(leaf)` (a leaf), composites rebuilt around them; iterative,
    for trees thousands of levels deep."""
    done: dict[int, Node] = {}  # id(node) -> its replacement
    stack: list[tuple[Node, bool]] = [(tree.root, False)]
    while stack:
        node, ready = stack.pop()
        if id(node) in done:
            continue
        if isinstance(node, LEAVES):
            done[id(node)] = fn(node)
            continue
        if not ready:
            stack.append((node, True))
            stack.extend((kid, False) for kid in children(node))
            continue
        kids = [done[id(k)] for k in children(node)]
        if isinstance(node, (Sequence, Fallback)):
            done[id(node)] = type(node)(kids, node.reactive, node.name)
        elif isinstance(node, RetryUntilSuccessful):
            done[id(node)] = RetryUntilSuccessful(kids[0], node.num_attempts, node.name)
        else:
            done[id(node)] = Inverter(kids[0], node.name)
    return Tree(done[id(tree.root)], tree.id)


def map_leaf_instances(tree: Tree, fn) -> Tree:
    """The tree with each leaf *occurrence* replaced by `fn(leaf)`, called once per place a leaf occupies, in
    `iter_nodes`' order (`map_leaves` calls it once per distinct leaf object); iterative."""
    order = list(iter_nodes(tree))
    replaced = iter([fn(n) for n in order if isinstance(n, LEAVES)][::-1])
    built: list[Node] = []
    for node in reversed(order):
        if isinstance(node, LEAVES):
            built.append(next(replaced))
            continue
        kids = [built.pop() for _ in children(node)]
        if isinstance(node, (Sequence, Fallback)):
            built.append(type(node)(kids, node.reactive, node.name))
        elif isinstance(node, RetryUntilSuccessful):
            built.append(RetryUntilSuccessful(kids[0], node.num_attempts, node.name))
        else:
            built.append(Inverter(kids[0], node.name))
    return Tree(built[0], tree.id)
