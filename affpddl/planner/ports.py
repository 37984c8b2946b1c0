"""The numbers in a planned tree's ports: what the geometry computed, as BT.CPP port values.

`geometry_of(expander, result, backend)` reads, for each action of the plan in the state the planner
predicted before it, the poses the geometric backend checked (through its public methods:
`tool_in_hand`, `reach_solution`, `pose_solution`, `target_pose`, `pose_point`) and gives them per
action and per pose name; `with_ports(tree, geometry)` writes them into the tree's leaves as the ports
the contract (`affpddl.bt.contract`) declares.  `pose_text` / `parse_pose` are the string form
(``x;y;z;qx;qy;qz;qw``, `repr` floats: parsing gives back the same doubles).

Sampled poses get declared names (`declared_names`): ``pose_1``, ``pose_2``, ... in the order the plan
first names them (a name no object of the problem has), each with its pose; regions keep their names.
Every action leaf of the tree carries its own numbers (`Geometry.leaves`): those of the state the planner
predicted before that leaf runs, read off the planner's own run of the tree (`Expander.run`), so the same
ground action at two places of a tree -- in two different predicted states -- gets two sets of numbers.  A
leaf that run does not reach has the numbers of its linked counterpart (an upper-level counterpart of a
brought-down action), else, in an alternative (`result.fallbacks`, which runs only when the action before it
failed), those of the state predicted before it along that alternative's own plan, else those of the same
ground action's first run, else of the state before the next action that runs after it in the tree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affpddl.bt import contract
from affpddl.bt import model as bt

RETREAT = 0.08  # m: how far a stroke's contact backs off (a push) or lifts off (a pull) the body after it


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(qx, qy, qz, qw) of a rotation matrix, qw >= 0 (Shepperd's method)."""
    t = float(np.trace(R))
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 0.0))
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = (v[0], v[1], v[2], (R[k, j] - R[j, k]) / s)
    n = math.sqrt(sum(c * c for c in q))
    q = tuple(float(c) / n for c in q)
    return q if q[3] >= 0 else tuple(-c for c in q)


def pose_numbers(T: np.ndarray) -> tuple[float, ...]:
    """The seven numbers of a 4x4 pose: x, y, z, qx, qy, qz, qw."""
    T = np.asarray(T, dtype=float)
    return tuple(float(v) for v in T[:3, 3]) + _quaternion(T[:3, :3])


def pose_text(T: np.ndarray) -> str:
    """A 4x4 pose as a port value: ``x;y;z;qx;qy;qz;qw``."""
    return ";".join(repr(v) for v in pose_numbers(T))


def poses_text(poses) -> str:
    """A list of 4x4 poses as a port value: pose texts joined by ``|``."""
    return "|".join(pose_text(T) for T in poses)


def parse_pose(text: str) -> tuple[float, ...]:
    """The seven numbers of a pose port value; ValueError when it is not one."""
    parts = text.split(";")
    if len(parts) != 7:
        raise ValueError(f"a pose is x;y;z;qx;qy;qz;qw (7 numbers), not {text!r}")
    return tuple(float(p) for p in parts)


def parse_poses(text: str) -> list[tuple[float, ...]]:
    return [parse_pose(p) for p in text.split("|")] if text else []


def point_pose(point) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(point, dtype=float)
    return T


@dataclass
class Geometry:
    """The numbers behind a plan: per ground action (name, args; sampled poses by their declared names) the
    motion ports, as 4x4 matrices or text; per pose name (a region or a declared sampled pose) its 4x4 pose;
    the names given to sampled poses (the planner's own name -> the declared one)."""

    actions: dict[tuple[str, tuple[str, ...]], dict[str, object]] = field(default_factory=dict)
    poses: dict[str, np.ndarray] = field(default_factory=dict)
    names: dict[str, str] = field(default_factory=dict)  # sampled pose name -> declared name
    # per action leaf of the tree, in `bt.iter_nodes` order: its ground action and motion ports (None: the
    # tree's leaves could not be matched to the planner's run; the ground action's numbers are used)
    leaves: list[tuple[tuple[str, tuple[str, ...]], dict[str, object]] | None] = field(default_factory=list)
    # per action of the plan, in the order the planner's run of the tree runs them: ground action, ports
    steps: list[tuple[tuple[str, tuple[str, ...]], dict[str, object]]] = field(default_factory=list)

    def port_values(self, action: tuple[str, tuple[str, ...]], ports: dict | None = None) -> dict[str, str]:
        """The motion ports as port values (the frame first): `ports`, else the ground action's first run's."""
        out = {}
        for key, value in (ports if ports is not None else self.actions.get(action, {})).items():
            if isinstance(value, str):
                out[key] = value
            elif isinstance(value, list):
                out[key] = poses_text(value)
            else:
                out[key] = pose_text(value)
        return out

    def as_data(self) -> dict:
        """JSON-ready: the same numbers as the ports (poses as [x, y, z, qx, qy, qz, qw])."""
        def conv(v):
            if isinstance(v, str):
                return v
            if isinstance(v, list):
                return [list(pose_numbers(T)) for T in v]
            return list(pose_numbers(v))

        return {
            "frame": contract.FRAME,
            "poses": {name: list(pose_numbers(T)) for name, T in self.poses.items()},
            "actions": [{"action": name, "args": list(args),
                         "ports": {k: conv(v) for k, v in ports.items()}}
                        for (name, args), ports in self.steps],
        }


def declared_names(plan, sampled: dict, taken) -> dict[str, str]:
    """Declared names for the sampled poses the plan names: pose_1, pose_2, ... (skipping taken names)."""
    out: dict[str, str] = {}
    taken = {t.lower() for t in taken}
    k = 0
    for _, args in plan:
        for a in args:
            if a in sampled and a not in out:
                k += 1
                while f"pose_{k}" in taken:
                    k += 1
                out[a] = f"pose_{k}"
    return out


def _run_states(expander, result):
    """The planner's own run of the tree (`Expander.run`, no time limit): (the run's tree -- the emitted tree's
    shape, every leaf linked by its search node's uid --, the search nodes by uid, [(act uid, state before it)]
    in run order, the final state)."""
    from affpddl.bt import tick

    seen: dict[str, object] = {}
    ran: list[tuple[str, object]] = []

    def engine(tree, condition_fn, action_fn, state, max_ticks, **options):
        seen["tree"] = tree

        def recording(leaf, s):
            new = action_fn(leaf, s)
            if new is not None:
                ran.append((leaf.link, s))
            return new

        return tick.run(tree, condition_fn, recording, state, max_ticks, events=False)

    deadline, expander.deadline = expander.deadline, None  # the plan is found: its numbers are not searched
    try:
        nodes: dict[str, object] = {}
        expander.to_bt(result.search_tree, nodes)
        final = expander.run(result.search_tree, engine=engine)[3]
    finally:
        expander.deadline = deadline
    return seen["tree"], nodes, ran, final


def _action_ports(expander, backend, act, state, motions_after, grasped: dict) -> dict[str, object]:
    """The motion ports of `act` in the predicted `state`; `motions_after`: the motions of the actions that run
    after it; `grasped`: body -> gripper pose when the hand closed on it (updated by a tool grasp or pick)."""
    from affpddl.semattach.contract import GRASP
    from affpddl.semattach.motions import ENGAGE_GAP

    domain = expander.domain
    told = expander.context(state, act.action)
    ports: dict[str, object] = {"frame": contract.FRAME}
    motion = contract.motion_of(domain, act.action)
    robot = backend.robot_name
    if motion in (contract.PUSH, contract.PULL):
        body = next((a for a in act.args if a in backend.world.bodies), None)
        where = next((a for a in act.args if a in backend.world.regions or a in backend.sampled), None)
        end = backend.pose_solution(where, robot, told, motion) if body and where else None
        target = backend.target_pose(body, where, told) if end is not None else None
        if end is not None and target is not None:
            # the stroke whose end the planner checked (canReachPose), begun where the body is now: the
            # end frame moved back along the motion by the body's way (the executor's first stroke too)
            _, C, F_end = end
            d = F_end[:3, 0].copy()
            d[2] = 0.0
            d /= max(float(np.linalg.norm(d)), 1e-12)
            way = float((target[:3, 3] - backend.pose_of(body, told)[:3, 3]) @ d)
            F = F_end.copy()
            F[:3, 3] -= d * way
            # the contact starts ENGAGE_GAP off the body: the stroke closes that gap, so it is that much
            # longer than the body's way, and the body ends at the target
            G, G_end = F @ np.linalg.inv(C), F_end @ np.linalg.inv(C)
            G_end[:3, 3] += d * ENGAGE_GAP
            back = G_end.copy()
            back[:3, 3] += RETREAT * (-d if motion == contract.PUSH else np.array([0.0, 0.0, 1.0]))
            ports.update(contact_in_gripper=C, engage=G, contact=F, stroke=[G, G_end], retreat=back,
                         target=target)
    elif motion == contract.TOOL:
        tool = next((a for a in act.args if a in backend.world.solids), None)
        held = backend.tool_in_hand(tool, state) if tool else None
        following = next((mo for mo in motions_after if mo in (contract.PUSH, contract.PULL)), None)
        if held is not None and held.grasps:
            mode = following if following in held.grasps else next(iter(held.grasps))
            g = held.grasps[mode]
            if g.pre_pick is not None:
                ports["pre_grasp"] = g.pre_pick
            ports.update(grasp=g.pick, approach=g.approach or "unknown", tool_in_gripper=g.T_tool_in_gripper)
            if held.contacts.get(mode):
                ports["contact_in_gripper"] = held.contacts[mode][0]
    elif motion == contract.PICK:
        body = next((a for a in act.args if a in backend.world.bodies), None)
        sol = backend.reach_solution(body, robot, told, GRASP) if body else None
        if sol is not None:
            ports["grasp"] = sol[2] @ np.linalg.inv(sol[1])
    elif motion == contract.RELEASE:
        body = next((a for a in act.args if a in grasped), None)
        if body is not None:
            ports["place"] = grasped[body]  # put back where it was taken from
    if motion in (contract.TOOL, contract.PICK) and "grasp" in ports:
        grasped.update({a: ports["grasp"] for a in act.args if a in backend.world.solids})
    return ports


def geometry_of(expander, result, backend) -> Geometry:
    """The numbers of the plan's actions, each in the state predicted before it (the planner's own answers);
    per action leaf of the emitted tree `result.tree`, those of the state before that leaf (module docstring)."""
    from affpddl.planner.expansion import Act

    fallbacks = list(getattr(result, "fallbacks", ()))  # the plans of the tree's alternatives
    geometry = Geometry(names=declared_names([s for p in [result.plan, *fallbacks] for s in p], backend.sampled,
                                             list(expander.objects) + list(backend.world.regions)))
    run_tree, nodes, ran, final = _run_states(expander, result)
    domain = expander.domain

    def name(args):
        return tuple(geometry.names.get(a, a) for a in args)

    # each alternative's plan in the states predicted along it: the numbers of the leaves the run never
    # reaches (an alternative runs only when the action before it failed), by ground action
    actions_by_name = {a.name: a for a in domain.actions}
    alternative: dict[tuple, dict[str, object]] = {}
    alternative_acts = []
    for steps in fallbacks:
        state, grasped_k = expander.initial, {}
        acts = [Act(actions_by_name[n], args, 0) for n, args in steps]
        for i, act in enumerate(acts):
            alternative_acts.append(act)
            after = [contract.motion_of(domain, a.action) for a in acts[i + 1:]]
            alternative.setdefault((act.action.name, act.args),
                                   _action_ports(expander, backend, act, state, after, grasped_k))
            state = expander.apply(act, state)

    for act in [nodes[uid] for uid, _ in ran] + alternative_acts:
        for k in contract.region_params(domain, act.action.params):
            where = act.args[k]
            T = backend.sampled.get(where)
            if T is None and backend.pose_point(where) is not None:
                T = point_pose(backend.pose_point(where))
            if T is not None:
                geometry.poses[geometry.names.get(where, where)] = T
    # the plan's actions in the order the run runs them, each in the state before it
    motions = [contract.motion_of(domain, nodes[uid].action) for uid, _ in ran]
    grasped: dict[str, np.ndarray] = {}
    by_uid: dict[str, dict[str, object]] = {}
    for i, (uid, state) in enumerate(ran):
        act = nodes[uid]
        ports = _action_ports(expander, backend, act, state, motions[i + 1:], grasped)
        by_uid.setdefault(uid, ports)
        ground = (act.action.name, name(act.args))
        geometry.steps.append((ground, ports))
        geometry.actions.setdefault(ground, ports)
    for (action_name, args), ports in alternative.items():
        geometry.actions.setdefault((action_name, name(args)), ports)
    # each action leaf of the emitted tree: matched, in walk order, with the run's tree (the same shape)
    emitted = [n for n in bt.iter_nodes(result.tree) if isinstance(n, bt.LEAVES)]
    ran_leaves = [n for n in bt.iter_nodes(run_tree) if isinstance(n, bt.LEAVES)]
    if len(emitted) != len(ran_leaves) or any(a.id != b.id or a.ports != b.ports
                                              for a, b in zip(emitted, ran_leaves)):
        geometry.leaves = [None for n in emitted if isinstance(n, bt.Action)]
        return geometry
    linked = {}  # uid -> the uid of the act it stands for (a brought-down action's upper counterpart)
    for uid, node in nodes.items():
        if isinstance(node, Act) and node.link is not None:
            linked[uid] = str(node.link)
            linked.setdefault(str(node.link), uid)
    first_of = {}
    for uid, _ in ran:
        first_of.setdefault((nodes[uid].action.name, nodes[uid].args), uid)
    order = {uid: i for i, (uid, _) in enumerate(ran)}
    actions = [leaf for leaf in ran_leaves if isinstance(leaf, bt.Action)]
    for j, leaf in enumerate(actions):
        act = nodes[leaf.link]
        ground = (act.action.name, name(act.args))
        uid = leaf.link if leaf.link in by_uid else linked.get(leaf.link)
        if uid not in by_uid and (act.action.name, act.args) in alternative:
            geometry.leaves.append((ground, alternative[(act.action.name, act.args)]))
            continue
        if uid not in by_uid:
            uid = first_of.get((act.action.name, act.args))
        if uid in by_uid:
            geometry.leaves.append((ground, by_uid[uid]))
            continue
        # never reached in the run: the state before the next action that runs after it in the tree
        later = [order[a.link] for a in actions[j + 1:] if a.link in order]
        k = min(later) if later else None
        state = ran[k][1] if k is not None else final
        motions_after = [contract.motion_of(domain, nodes[u].action) for u, _ in ran[k:]] if k is not None else []
        geometry.leaves.append((ground, _action_ports(expander, backend, act, state, motions_after, dict(grasped))))
    return geometry


def with_ports(tree: bt.Tree, domain, geometry: Geometry) -> bt.Tree:
    """The tree with declared names for sampled poses, a `<port>_pose` port after each parameter that names a
    pose, and each action leaf's own motion ports (`Geometry.leaves`, `Geometry.port_values`), in the
    contract's order."""
    condition_ids, action_ids = bt.leaf_ids([p.name for p in domain.predicates.values()],
                                            [a.name for a in domain.actions])
    schema = {i: p for p, i in ((p, condition_ids[p.name]) for p in domain.predicates.values())}
    acts = {action_ids[a.name]: a for a in domain.actions}
    regions: dict[str, list[int]] = {}
    count = iter(range(len(geometry.leaves)))

    def leaf(node: bt.Leaf) -> bt.Leaf:
        item = acts.get(node.id) if isinstance(node, bt.Action) else schema.get(node.id)
        own = geometry.leaves[next(count)] if isinstance(node, bt.Action) and geometry.leaves else None
        if item is None:
            return node
        if node.id not in regions:
            regions[node.id] = contract.region_params(domain, item.params)
        ports = [(k, geometry.names.get(v, v)) for k, v in node.ports]
        args = tuple(v for _, v in ports)
        for i in regions[node.id]:
            T = geometry.poses.get(ports[i][1])
            if T is not None:
                ports.append((f"{ports[i][0]}_pose", pose_text(T)))
        if isinstance(node, bt.Action):
            ports += list(geometry.port_values((item.name, args), own[1] if own is not None else None).items())
        return type(node)(node.id, tuple(ports), node.link)

    return bt.map_leaf_instances(tree, leaf)
