"""The arm's kinematic chain packed for the compiled kernel (`_ik.c`, the optional extension
`affpddl.semattach.kinematics._ik` that setup.py builds): the joints' fixed placements, axes and limits, and the
tool frame, read once from the Pinocchio model.

    chain(model, frame_id)  -> Chain     cached per model and frame; Chain.packed is None when it cannot be packed
    Chain.fk(q), Chain.jacobian(q)       the compiled FK (4x4) and Jacobian (6 x nv, world-aligned at the frame)

A chain holds revolute, unbounded revolute and prismatic joints of one degree of freedom (at most 32); a model with
any other joint, or one whose packed FK and Jacobian do not equal Pinocchio's to 1e-9 at a few configurations, is
not packed (its IK runs on the Python path).  `_ik` is None when the extension is not built.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import pinocchio as pin

try:
    from . import _ik
except ImportError:  # not built: the Python path
    _ik = None

__all__ = ["Chain", "chain"]


class Chain:
    """A model's joints packed for the compiled path, for one tool frame; `packed` is None when it cannot be."""

    HEAD, STRIDE = 16, 22  # the layout of _ik.c
    KINDS = {"REVOLUTE": 0, "UNBOUNDED": 1, "PRISMATIC": 2}

    def __init__(self, model, frame_id: int) -> None:
        self.packed: np.ndarray | None = self._pack(model, frame_id)
        if self.packed is not None and not self._agrees(model, frame_id):
            self.packed = None  # pragma: no cover - a joint the packing read wrongly: the Python path instead

    @classmethod
    def _pack(cls, model, frame_id: int) -> np.ndarray | None:
        n = model.njoints - 1
        if not 1 <= n <= 32:
            return None
        frame = model.frames[frame_id]
        T = frame.placement
        head = [n, model.nq, model.nv, frame.parentJoint, *T.rotation.ravel(), *T.translation]
        rows = []
        q0 = pin.neutral(model)
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            name = j.shortname()
            if j.nv != 1 or j.nq not in (1, 2):
                return None
            jd = j.createData()
            j.calc(jd, q0)
            S = np.asarray(jd.S, dtype=float).reshape(6)
            lin, ang = S[:3], S[3:]
            if name.startswith(("JointModelR", "JointModelRevolute")) and not lin.any():
                kind, axis = (cls.KINDS["UNBOUNDED"] if j.nq == 2 else cls.KINDS["REVOLUTE"]), ang
                if (j.nq == 2) != ("RUB" in name or "Unbounded" in name):
                    return None
            elif name.startswith(("JointModelP", "JointModelPrismatic")) and not ang.any() and j.nq == 1:
                kind, axis = cls.KINDS["PRISMATIC"], lin
            else:
                return None
            unit = [k for k in range(3) if axis[k] == 1.0 and not np.delete(axis, k).any()]
            aligned = unit[0] if unit and name[-1] in "XYZ" else -1
            P = model.jointPlacements[jid]
            lo, hi = (model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]) if j.nq == 1 \
                else (-math.inf, math.inf)
            rows.append([kind, model.parents[jid], j.idx_q, j.idx_v, aligned, *axis, *P.rotation.ravel(),
                         *P.translation, lo, hi])
        return np.ascontiguousarray(np.concatenate([head] + rows), dtype=float)

    def _agrees(self, model, frame_id: int, samples: int = 8) -> bool:
        """The packed chain's FK and Jacobian against Pinocchio's at a few configurations."""
        if _ik is None:
            return True
        data = model.createData()
        rng = np.random.default_rng(0)
        for _ in range(samples):
            q = pin.integrate(model, pin.neutral(model), rng.uniform(-math.pi, math.pi, model.nv))
            J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
            T = data.oMf[frame_id].homogeneous
            if not (np.allclose(self.fk(q), T, atol=1e-9, rtol=0)
                    and np.allclose(self.jacobian(q), J, atol=1e-9, rtol=0)):
                return False
        return True

    def fk(self, q: np.ndarray) -> np.ndarray:
        out = np.empty(16)
        _ik.fk(self.packed, np.ascontiguousarray(q, dtype=float), out)
        return out.reshape(4, 4)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        nv = int(self.packed[2])
        out = np.empty(6 * nv)
        _ik.jacobian(self.packed, np.ascontiguousarray(q, dtype=float), out)
        return out.reshape(6, nv)


_CHAINS: "weakref.WeakKeyDictionary[object, dict[int, Chain]]" = weakref.WeakKeyDictionary()


_LAST: list = [None, -1, None]  # (model, frame id, Chain) of the last lookup: most calls are for the same arm


def chain(model, frame_id: int) -> Chain:
    """The packed chain of a Pinocchio model for a tool frame (computed once per model and frame)."""
    if _LAST[0] is model and _LAST[1] == frame_id:
        return _LAST[2]
    per = _CHAINS.setdefault(model, {})
    if frame_id not in per:
        per[frame_id] = Chain(model, frame_id)
    _LAST[:] = [model, frame_id, per[frame_id]]
    return per[frame_id]
