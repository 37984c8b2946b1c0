"""Least-squares superquadric fitting with an analytic Jacobian (thesis ch. 5.1.2).

Model (local frame x_L = Rᵀ(x − t)):

    F(x_L) = (|x/a1|^(2/ε2) + |y/a2|^(2/ε2))^(ε2/ε1) + |z/a3|^(2/ε1)

evaluated as log F with logaddexp so that small exponents (ε → 0.1, powers up to 20) never overflow.
Residual per point: the radial distance r = ‖x_L‖·(1 − F^(−ε1/2)), minimised with
`scipy.optimize.least_squares(method="trf", loss="soft_l1")`.

Parameters θ = (a1, a2, a3, ε1, ε2, t, w): w are X-Y-Z Euler angles of a rotation *relative to the start
frame R0* (R = R0·Rx(wx)·Ry(wy)·Rz(wz)); they stay near 0, far from gimbal lock.

Jacobian (derived by hand; `jacobian_fd_check` in the tests compares it with finite differences).
With ρ = ‖x_L‖, G = exp(−ε1/2·log F), r = ρ(1 − G):

    ∂r/∂θ = (1 − G)·∂ρ/∂θ + ρ·G·(½·log F·∂ε1/∂θ + ε1/2·∂log F/∂θ)

Write u = (2/ε2)(log|x| − log a1), v = (2/ε2)(log|y| − log a2), A = logaddexp(u, v),
T1 = (ε2/ε1)·A, T2 = (2/ε1)(log|z| − log a3), log F = logaddexp(T1, T2),
softmax weights pu = e^(u−A), pv = e^(v−A), w1 = e^(T1−log F), w2 = e^(T2−log F). Then

    ∂log F/∂x = 2·w1·pu/(ε1·x)        ∂log F/∂a1 = −2·w1·pu/(ε1·a1)
    ∂log F/∂y = 2·w1·pv/(ε1·y)        ∂log F/∂a2 = −2·w1·pv/(ε1·a2)
    ∂log F/∂z = 2·w2/(ε1·z)           ∂log F/∂a3 = −2·w2/(ε1·a3)
    ∂log F/∂ε1 = −(w1·T1 + w2·T2)/ε1         ∂log F/∂ε2 = w1·(A − pu·u − pv·v)/ε1
    ∂x_L/∂t = −Rᵀ                     ∂x_L/∂w_k = (∂R/∂w_k)ᵀ(x − t)

and ∂ρ/∂x_L = x_L/ρ. Everything is vectorised over the points; one evaluation of residual and Jacobian
shares the intermediate arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

_TINY = 1e-12
_EXP_CLIP = 60.0

__all__ = ["Superquadric", "fit_superquadric", "residuals_and_jacobian", "pack", "unpack"]


@dataclass(frozen=True)
class Superquadric:
    """A fitted superquadric. `rotation` columns are the local x, y, z axes in the world frame."""

    sizes: tuple[float, float, float]  # half-extents a1, a2, a3 (m)
    shape: tuple[float, float]  # ε1 (along z), ε2 (in the x-y plane)
    translation: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]  # 3x3, row-major
    cost: float  # final least-squares cost (robust loss)
    rms: float  # RMS radial residual (m)
    nfev: int

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.rotation, dtype=float)

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self.translation, dtype=float)

    @property
    def a(self) -> np.ndarray:
        return np.asarray(self.sizes, dtype=float)

    def axes_by_size(self) -> list[tuple[float, np.ndarray]]:
        """(half-extent, world axis) from the longest to the shortest."""
        order = np.argsort(-self.a, kind="stable")
        return [(float(self.a[i]), self.R[:, i].copy()) for i in order]

    @property
    def long_axis(self) -> np.ndarray:
        return self.axes_by_size()[0][1]

    def radial_residuals(self, points: np.ndarray) -> np.ndarray:
        theta = np.r_[self.a, self.shape, self.t, 0.0, 0.0, 0.0]
        r, _ = residuals_and_jacobian(theta, np.asarray(points, float), self.R, jac=False)
        return r


def _euler(w: np.ndarray):
    cx, sx = np.cos(w[0]), np.sin(w[0])
    cy, sy = np.cos(w[1]), np.sin(w[1])
    cz, sz = np.cos(w[2]), np.sin(w[2])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    dRx = np.array([[0, 0, 0], [0, -sx, -cx], [0, cx, -sx]])
    dRy = np.array([[-sy, 0, cy], [0, 0, 0], [-cy, 0, -sy]])
    dRz = np.array([[-sz, -cz, 0], [cz, -sz, 0], [0, 0, 0]])
    return Rx, Ry, Rz, dRx, dRy, dRz


def pack(a, e, t, w) -> np.ndarray:
    return np.r_[a, e, t, w].astype(float)


def unpack(theta: np.ndarray):
    return theta[0:3], theta[3:5], theta[5:8], theta[8:11]


def residuals_and_jacobian(theta: np.ndarray, P: np.ndarray, R0: np.ndarray, jac: bool = True):
    """Radial residuals (N,) and, if `jac`, their Jacobian (N, 11) with respect to θ."""
    a, (e1, e2), t, w = unpack(theta)
    Rx, Ry, Rz, dRx, dRy, dRz = _euler(w)
    RyRz = Ry @ Rz
    R = R0 @ Rx @ RyRz
    D = P - t
    XL = D @ R  # rows: Rᵀ(x − t)
    absx = np.maximum(np.abs(XL), _TINY)
    lx = np.log(absx)
    la = np.log(a)
    u = (2.0 / e2) * (lx[:, 0] - la[0])
    v = (2.0 / e2) * (lx[:, 1] - la[1])
    A = np.logaddexp(u, v)
    T1 = (e2 / e1) * A
    T2 = (2.0 / e1) * (lx[:, 2] - la[2])
    logF = np.logaddexp(T1, T2)
    rho = np.sqrt(np.einsum("ij,ij->i", XL, XL))
    G = np.exp(np.clip(-0.5 * e1 * logF, -_EXP_CLIP, _EXP_CLIP))
    r = rho * (1.0 - G)
    if not jac:
        return r, None

    pu = np.exp(u - A)
    pv = np.exp(v - A)
    w1 = np.exp(T1 - logF)
    w2 = np.exp(T2 - logF)
    # d logF / d x_L; sign(x)/|x| = 1/x with the clipped magnitude
    sgn = np.where(XL >= 0, 1.0, -1.0)
    inv = sgn / absx
    dF_dXL = np.empty_like(XL)
    dF_dXL[:, 0] = (2.0 / e1) * w1 * pu * inv[:, 0]
    dF_dXL[:, 1] = (2.0 / e1) * w1 * pv * inv[:, 1]
    dF_dXL[:, 2] = (2.0 / e1) * w2 * inv[:, 2]
    rG = rho * G
    k = 0.5 * e1 * rG  # coefficient of d logF in dr
    rho_safe = np.maximum(rho, _TINY)
    g = ((1.0 - G) / rho_safe)[:, None] * XL + k[:, None] * dF_dXL  # dr / d x_L

    J = np.empty((P.shape[0], 11))
    J[:, 0] = k * (-(2.0 / e1) * w1 * pu / a[0])
    J[:, 1] = k * (-(2.0 / e1) * w1 * pv / a[1])
    J[:, 2] = k * (-(2.0 / e1) * w2 / a[2])
    J[:, 3] = rG * 0.5 * logF + k * (-(w1 * T1 + w2 * T2) / e1)
    J[:, 4] = k * (w1 * (A - pu * u - pv * v) / e1)
    J[:, 5:8] = -g @ R.T
    dR = (R0 @ dRx @ RyRz, R0 @ Rx @ dRy @ Rz, R0 @ Rx @ Ry @ dRz)
    for i, dRi in enumerate(dR):
        J[:, 8 + i] = np.einsum("ij,ij->i", g, D @ dRi)
    return r, J


class _Problem:
    """Shares one evaluation between least_squares' `fun` and `jac` calls."""

    def __init__(self, P: np.ndarray, R0: np.ndarray):
        self.P, self.R0 = P, R0
        self._key: bytes | None = None
        self._val = None

    def _eval(self, theta):
        key = theta.tobytes()
        if key != self._key:
            self._val = residuals_and_jacobian(theta, self.P, self.R0)
            self._key = key
        return self._val

    def fun(self, theta):
        return self._eval(theta)[0]

    def jac(self, theta):
        return self._eval(theta)[1]


def _pca(P: np.ndarray):
    c = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c, full_matrices=False)
    axes = Vt  # rows, by decreasing variance
    # deterministic sign: the largest component of each axis positive
    for i in range(3):
        if axes[i][np.argmax(np.abs(axes[i]))] < 0:
            axes[i] = -axes[i]
    proj = (P - c) @ axes.T
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    centre = c + ((lo + hi) / 2.0) @ axes
    half = np.maximum((hi - lo) / 2.0, 1e-4)
    return centre, axes, half


# (index of the PCA axis used as local x, y, z): z (the ε1 axis) is each PCA axis in turn
_PERMUTATIONS = ((1, 2, 0), (0, 2, 1), (0, 1, 2))
_SHAPE_SEEDS = ((1.0, 1.0), (0.3, 0.3))


def fit_superquadric(
    points: np.ndarray,
    *,
    shape_seeds: tuple[tuple[float, float], ...] = _SHAPE_SEEDS,
    permutations: tuple[tuple[int, int, int], ...] = _PERMUTATIONS,
    max_nfev: int = 60,
    screen_nfev: int = 6,
    screen_points: int = 200,
    refine: int = 2,
    tol: float = 1e-8,
    f_scale: float | None = None,
) -> Superquadric:
    """Fit one superquadric to surface points (N, 3); deterministic.

    Starts from the PCA frame (the centre of the PCA bounding box, half-extents as sizes); each axis
    permutation × ε seed is a start, and the start with the lowest cost wins. Bounds: sizes within
    [0.3, 1.5]× the PCA half-extent, ε within [0.1, 2], the centre within ± the half-extents.
    """
    P = np.ascontiguousarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 11:
        raise ValueError("fit_superquadric needs an (N >= 11, 3) array of points")
    centre, axes, half = _pca(P)
    diag = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))
    fs = f_scale if f_scale is not None else max(0.01 * diag, 1e-4)
    stride = max(1, P.shape[0] // screen_points)
    starts = []
    for perm in permutations:
        R0 = axes[list(perm)].T.copy()  # columns = local x, y, z
        if np.linalg.det(R0) < 0:
            R0[:, 0] = -R0[:, 0]
        a0 = half[list(perm)]
        lo_t, hi_t = centre - half.max(), centre + half.max()
        lb = np.r_[0.3 * a0, 0.1, 0.1, lo_t, -np.pi, -np.pi, -np.pi]
        ub = np.r_[1.5 * a0, 2.0, 2.0, hi_t, np.pi, np.pi, np.pi]
        prob, sprob = _Problem(P, R0), _Problem(P[::stride], R0)
        for e in shape_seeds:
            starts.append((prob, sprob, R0, pack(a0, e, centre, np.zeros(3)), (lb, ub)))

    def run(prob, x0, bounds, nfev):
        return least_squares(prob.fun, x0, jac=prob.jac, bounds=bounds, method="trf", loss="soft_l1",
                             f_scale=fs, max_nfev=nfev, x_scale="jac", ftol=tol, xtol=tol, gtol=tol)

    # screen every start briefly on a subsample, then run the best `refine` of them (those within
    # 1.5x of the best screened cost) to convergence on all points
    screened = []
    for i, (_, sprob, R0, x0, bounds) in enumerate(starts):
        res = run(sprob, x0, bounds, screen_nfev)
        screened.append((res.cost, i, res))
    screened.sort(key=lambda c: (c[0], c[1]))
    best = None
    for cost0, i, res0 in screened[:refine]:
        if cost0 > 1.5 * screened[0][0] + 1e-15:
            break
        prob, _, R0, _, bounds = starts[i]
        res = run(prob, res0.x, bounds, max_nfev)
        if best is None or res.cost < best[0].cost - 1e-15:
            best = (res, R0)
    res, R0 = best
    a, e, t, w = unpack(res.x)
    Rx, Ry, Rz, *_ = _euler(w)
    R = R0 @ Rx @ Ry @ Rz
    rr = res.fun
    return Superquadric(
        sizes=tuple(float(x) for x in a), shape=(float(e[0]), float(e[1])),
        translation=tuple(float(x) for x in t), rotation=tuple(tuple(float(x) for x in row) for row in R),
        cost=float(res.cost), rms=float(np.sqrt(np.mean(rr ** 2))), nfev=int(res.nfev),
    )
