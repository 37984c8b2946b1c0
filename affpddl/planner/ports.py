"""The numbers in a planned tree's ports: what the geometry computed, as BT.CPP port values.

`geometry_of(expander, result, backend)` reads, for each action of the plan in the state the planner
predicted before it, the poses the geometric backend checked (through its public methods:
`tool_in_hand`, `reach_solution`, `pose_solution`, `target_pose`, `pose_point`) and gives them per
action and per pose name; `with_ports(tree, geometry)` writes them into the tree's leaves as the ports
the contract (`affpddl.bt.contract`) declares.  `pose_text` / `parse_pose` are the string form
(``x;y;z;qx;qy;qz;qw``, `repr` floats: parsing gives back the same doubles).

Sampled poses get declared names (`declared_names`): ``pose_1``, ``pose_2``, ... in the order the plan
first names them (a name no object of the problem has), each with its pose; regions keep their names.
The same ground action run twice in one plan gets the numbers of its first run.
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

    def port_values(self, action: tuple[str, tuple[str, ...]]) -> dict[str, str]:
        """The action's motion ports as port values (the frame first)."""
        out = {}
        for key, value in self.actions.get(action, {}).items():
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
                        for (name, args), ports in self.actions.items()],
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


def geometry_of(expander, result, backend, names: dict[str, str] | None = None) -> Geometry:
    """The numbers of the plan's actions, each in the state predicted before it (the planner's own answers);
    then those of the fallback plans (`result.fallbacks`: the tree's alternatives) that the plan does not run,
    each in the state predicted before it in its fallback plan.  `names`: the declared names to use."""
    from affpddl.planner.expansion import Act
    from affpddl.semattach.contract import GRASP
    from affpddl.semattach.motions import ENGAGE_GAP

    domain = expander.domain
    if names is None:
        names = declared_names([s for p in [result.plan, *getattr(result, "fallbacks", ())] for s in p],
                               backend.sampled, list(expander.objects) + list(backend.world.regions))
    if getattr(result, "fallbacks", ()):
        import dataclasses

        geometry = geometry_of(expander, dataclasses.replace(result, fallbacks=[]), backend, names)
        for plan in result.fallbacks:
            more = geometry_of(expander, dataclasses.replace(result, plan=plan, fallbacks=[]), backend, names)
            for key, ports in more.actions.items():
                geometry.actions.setdefault(key, ports)
            for key, T in more.poses.items():
                geometry.poses.setdefault(key, T)
        return geometry
    actions = {a.name: a for a in domain.actions}
    geometry = Geometry(names=names)
    state = expander.initial
    plan = [Act(actions[name], args, 0) for name, args in result.plan]
    motions = [contract.motion_of(domain, act.action) for act in plan]
    grasped: dict[str, np.ndarray] = {}  # body -> gripper_link when the hand closed on it
    for i, act in enumerate(plan):
        told = expander.context(state, act.action)
        ports: dict[str, object] = {"frame": contract.FRAME}
        motion = motions[i]
        for k in contract.region_params(domain, act.action.params):
            where = act.args[k]
            T = backend.sampled.get(where)
            if T is None and backend.pose_point(where) is not None:
                T = point_pose(backend.pose_point(where))
            if T is not None:
                geometry.poses[geometry.names.get(where, where)] = T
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
            following = next((mo for mo in motions[i + 1:] if mo in (contract.PUSH, contract.PULL)), None)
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
        geometry.actions.setdefault((act.action.name, tuple(geometry.names.get(a, a) for a in act.args)), ports)
        state = expander.apply(act, state)
    return geometry


def with_ports(tree: bt.Tree, domain, geometry: Geometry) -> bt.Tree:
    """The tree with declared names for sampled poses, a `<port>_pose` port after each parameter that names a
    pose, and each action's motion ports (`Geometry.port_values`), in the contract's order."""
    condition_ids, action_ids = bt.leaf_ids([p.name for p in domain.predicates.values()],
                                            [a.name for a in domain.actions])
    schema = {i: p for p, i in ((p, condition_ids[p.name]) for p in domain.predicates.values())}
    acts = {action_ids[a.name]: a for a in domain.actions}
    regions: dict[str, list[int]] = {}

    def leaf(node: bt.Leaf) -> bt.Leaf:
        item = acts.get(node.id) if isinstance(node, bt.Action) else schema.get(node.id)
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
            ports += list(geometry.port_values((item.name, args)).items())
        return type(node)(node.id, tuple(ports), node.link)

    return bt.map_leaves(tree, leaf)
