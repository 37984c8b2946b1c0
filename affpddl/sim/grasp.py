"""Grasps in a simulated world: what the hand holds, as a fixed constraint, and the hand's collisions with it.

A grasp is a fixed constraint (`JOINT_FIXED`, max force 1000 N) between the end-effector link and the body at
their relative pose when it is made; the model's fingers are fixed closed, so the hand's links (the end effector
and every link below it) stop colliding with the body while the hand moves in to take it (`reach_around`) and
while it holds it (`attach`).  After a release (`detach`) or a grasp given up (`withdraw`) those collisions come
back as soon as the hand and the body no longer overlap (checked after every physics step by `SimWorld.step`).

`Grasping` is a mixin of `SimWorld` (affpddl.sim.world): it reads the robot's links and the bodies' ids and
links there, and keeps its state in `_attached` (body, constraint, hand links), `_reaching` and `_reenable`,
which `SimWorld.__init__` sets (`ArmMoves.set_arm` carries the held body along).
"""

from __future__ import annotations

from affpddl.sim.physics import from_pb, inverse, pb, to_pb


class Grasping:
    """Taking, holding and releasing a body with the hand (module docstring)."""

    def _hand_links(self) -> list[int]:
        """The end-effector link and every link below it."""
        c = self.client
        ee = self.link_index[self.end_effector]
        out = [ee]
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            parent = pb.getJointInfo(self.robot, j, physicsClientId=c)[16]
            if parent in out and j not in out:
                out.append(j)
        return out

    def attach(self, body: str) -> None:
        """Grasp: a fixed constraint between the end-effector link and the body at their present relative pose;
        the hand's collisions with the body are disabled (the fingers close around it)."""
        if self._attached is not None:
            raise RuntimeError(f"already holding {self._attached[0]}")
        c = self.client
        bid = self.bodies[body]
        ee = self.link_index[self.end_effector]
        st = pb.getLinkState(self.robot, ee, computeForwardKinematics=1, physicsClientId=c)
        link_com = from_pb(st[0], st[1])
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
        body_com = from_pb(pos, orn)
        rel = inverse(link_com) @ body_com  # body's inertial frame in the link's inertial frame
        ppos, porn = to_pb(rel)
        cid = pb.createConstraint(self.robot, ee, bid, -1, pb.JOINT_FIXED, [0, 0, 0], ppos, [0, 0, 0],
                                  parentFrameOrientation=porn, childFrameOrientation=[0, 0, 0, 1],
                                  physicsClientId=c)
        pb.changeConstraint(cid, maxForce=1000.0, physicsClientId=c)
        hand = self._hand_links()
        self._reenable = [(b, links) for b, links in self._reenable if b != bid]
        for link in hand:
            for part in self._links[bid]:
                pb.setCollisionFilterPair(self.robot, bid, link, part, 0, physicsClientId=c)
        self._attached = (body, cid, hand)
        self._reaching = None

    def reach_around(self, body: str) -> None:
        """The hand opens to take the body: its collisions with the body are off while it moves in (the model's
        fingers are fixed closed; open, they pass around the part they will close on, and do not shove the body
        ahead of the grasp).  `attach` keeps them off; `withdraw` (a grasp given up) turns them back on as soon
        as the hand is clear of the body."""
        c = self.client
        bid = self.bodies[body]
        hand = self._hand_links()
        self._reenable = [(b, links) for b, links in self._reenable if b != bid]
        for link in hand:
            for part in self._links[bid]:
                pb.setCollisionFilterPair(self.robot, bid, link, part, 0, physicsClientId=c)
        self._reaching = (bid, hand)

    def withdraw(self) -> None:
        """Give up the grasp `reach_around` began: the hand's collisions with the body come back once apart."""
        if self._reaching is not None:
            self._reenable.append(self._reaching)
            self._reaching = None
            self._try_reenable()

    def detach(self) -> str | None:
        """Release the held body (None when nothing is held).  The hand's collisions with it come back as soon
        as the two no longer overlap (the fingers open)."""
        if self._attached is None:
            return None
        body, cid, hand = self._attached
        pb.removeConstraint(cid, physicsClientId=self.client)
        self._attached = None
        self._reenable.append((self.bodies[body], hand))
        self._try_reenable()
        return body

    def _try_reenable(self) -> None:
        keep = []
        for bid, links in self._reenable:
            near = any(pb.getClosestPoints(self.robot, bid, 0.002, linkIndexA=link, physicsClientId=self.client)
                       for link in links)
            if near:
                keep.append((bid, links))
            else:
                for link in links:
                    for part in self._links[bid]:
                        pb.setCollisionFilterPair(self.robot, bid, link, part, 1, physicsClientId=self.client)
        self._reenable = keep

    def held(self) -> str | None:
        """The name of the held body, or None."""
        return None if self._attached is None else self._attached[0]
