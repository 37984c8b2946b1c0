"""Contacts in a simulated world: which shapes touch, where, how deep and how hard.

Only penetrating contact points (PyBullet's contactDistance < 0) are reported, named by body, obstacle or robot
(the floor plane as "floor"), the robot's side with its link.  `contacts` asks PyBullet to detect them for the
present state, so they hold after a teleport too; `robot_hit` reads those of the last physics step (what
`SimWorld.move_arm` checks after each one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from affpddl.sim.physics import pb


@dataclass(frozen=True)
class Contact:
    """One contact point (only those with contactDistance < 0 are reported)."""

    a: str  # body, obstacle or robot name
    b: str
    link_a: str | None  # the robot link when a is the robot, else None
    link_b: str | None
    position_a: tuple[float, float, float]  # on a, world frame
    position_b: tuple[float, float, float]
    normal: tuple[float, float, float]  # on b, pointing from b to a
    distance: float  # negative: penetration depth
    force: float  # normal force (N) of the last step


def contacts(sim, a: str, b: str | None = None) -> list[Contact]:
    """The penetrating contact points between a and b (or a and anything) in the SimWorld `sim`, detected now."""
    c = sim.client
    pb.performCollisionDetection(physicsClientId=c)
    ia = sim._id(a)
    pts = pb.getContactPoints(bodyA=ia, physicsClientId=c) if b is None else \
        pb.getContactPoints(bodyA=ia, bodyB=sim._id(b), physicsClientId=c)
    return [contact_of(sim, p) for p in pts if p[8] < 0]


def contact_of(sim, p) -> Contact:
    """The Contact of one PyBullet contact point `p` (a getContactPoints tuple)."""
    def link(body, idx):
        return sim._link_names.get(idx) if body == sim.robot else None

    return Contact(sim._names.get(p[1], "floor" if p[1] == sim.floor else str(p[1])),
                   sim._names.get(p[2], "floor" if p[2] == sim.floor else str(p[2])),
                   link(p[1], p[3]), link(p[2], p[4]), tuple(p[5]), tuple(p[6]), tuple(p[7]), float(p[8]),
                   float(p[9]))


def robot_hit(sim, allowed: Iterable[str]) -> Contact | None:
    """A penetrating contact of a robot link with an obstacle not in `allowed` (from the last step)."""
    allowed_ids = {sim.obstacles[n] for n in allowed if n in sim.obstacles}
    watch = set(sim.obstacles.values()) - allowed_ids
    if not watch:
        return None
    for p in pb.getContactPoints(bodyA=sim.robot, physicsClientId=sim.client):
        if p[2] in watch and p[8] < 0:
            return contact_of(sim, p)
    return None
