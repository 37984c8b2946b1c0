"""Dev-time (run by hand, then write.py): fit conservative primitives to the manufacturer's Fetch collision meshes (read, not copied)."""
import numpy as np, trimesh, json, sys
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation as Rot
import pathlib, rtbdata
HERE = pathlib.Path(__file__).resolve().parent
M = str(pathlib.Path(rtbdata.__file__).parent / 'xacro' / 'fetch_description' / 'meshes') + '/'
MARGIN = 0.001

def T(xyz, rpy):
    t = np.eye(4); t[:3, :3] = Rot.from_euler('xyz', rpy).as_matrix(); t[:3, 3] = xyz; return t

# (target link, mesh, transform of mesh in target link frame, slicing axis)
SRC = [
    ('base_link', 'base_link_collision', T([0,0,0],[0,0,0]), 2),
    ('base_link', 'torso_fixed_link', T([-0.086875,0,0.377425],[0,0,0]), 2),
    ('base_link', 'estop_link', T([-0.12465,0.23892,0.31127],[1.5708,0,0]), 0),
    ('base_link', 'laser_link', T([0.235,0,0.2878],[np.pi,0,0]), 0),
    ('torso_lift_link', 'torso_lift_link_collision', np.eye(4), 2),
    ('torso_lift_link', 'bellows_link_collision', np.eye(4), 2),
    ('shoulder_pan_link', 'shoulder_pan_link_collision', np.eye(4), 0),
    ('shoulder_lift_link', 'shoulder_lift_link_collision', np.eye(4), 0),
    ('upperarm_roll_link', 'upperarm_roll_link_collision', np.eye(4), 0),
    ('elbow_flex_link', 'elbow_flex_link_collision', np.eye(4), 0),
    ('forearm_roll_link', 'forearm_roll_link_collision', np.eye(4), 0),
    ('wrist_flex_link', 'wrist_flex_link_collision', np.eye(4), 0),
    ('wrist_roll_link', 'wrist_roll_link_collision', np.eye(4), 0),
    ('gripper_link', 'gripper_link', np.eye(4), 0),
    ('gripper_link', 'r_gripper_finger_link', T([0,0.015425+0.101425,0],[0,0,0]), 0),
    ('gripper_link', 'l_gripper_finger_link', T([0,-0.015425-0.101425,0],[0,0,0]), 0),
]

def clip(hull, axis, a, b):
    v = hull.vertices; e = hull.edges_unique
    pts = [v[(v[:, axis] >= a) & (v[:, axis] <= b)]]
    for c in (a, b):
        p, q = v[e[:, 0]], v[e[:, 1]]
        s = (p[:, axis] - c) * (q[:, axis] - c) < 0
        t = (c - p[s, axis]) / (q[s, axis] - p[s, axis])
        pts.append(p[s] + t[:, None] * (q[s] - p[s]))
    return np.vstack(pts)

def circle(P):
    c0 = (P.min(0) + P.max(0)) / 2
    f = lambda c: np.max(np.hypot(*(P - c).T))
    r = minimize(f, c0, method='Nelder-Mead', options=dict(xatol=1e-6, fatol=1e-7))
    c = r.x if r.fun < f(c0) else c0
    return c, f(c)

def fit(P):
    """smallest of: box (AABB), cylinder about x, y or z.  returns (volume, shape dict)"""
    lo, hi = P.min(0) - MARGIN, P.max(0) + MARGIN
    best = (np.prod(hi - lo), dict(type='box', size=(hi - lo).tolist(), xyz=((hi + lo) / 2).tolist(), rpy=[0, 0, 0]))
    for ax in range(3):
        o = [i for i in range(3) if i != ax]
        c, r = circle(P[:, o]); r += MARGIN
        L = hi[ax] - lo[ax]
        vol = np.pi * r * r * L
        if vol < best[0]:
            xyz = np.zeros(3); xyz[o] = c; xyz[ax] = (hi[ax] + lo[ax]) / 2
            rpy = [[0, np.pi / 2, 0], [np.pi / 2, 0, 0], [0, 0, 0]][ax]
            best = (vol, dict(type='cylinder', radius=r, length=L, xyz=xyz.tolist(), rpy=rpy))
    return best

def slab_fit(hull, axis, n=12, lam=3e-5):
    lo, hi = hull.vertices[:, axis].min(), hull.vertices[:, axis].max()
    cuts = np.linspace(lo, hi, n + 1)
    memo = {}
    def seg(i, j):
        if (i, j) not in memo:
            memo[(i, j)] = fit(clip(hull, axis, cuts[i], cuts[j]))
        return memo[(i, j)]
    best = {0: (0.0, [])}
    for j in range(1, n + 1):
        best[j] = min(((best[i][0] + seg(i, j)[0] + lam, best[i][1] + [seg(i, j)[1]]) for i in range(j)), key=lambda t: t[0])
    return best[n]

out = {}
for link, mesh, tf, axis in SRC:
    m = trimesh.load(M + mesh + '.STL'); m.apply_transform(tf)
    hull = m.convex_hull
    cost, shapes = slab_fit(hull, axis)
    print(f'{link:20s} {mesh:28s} hull {hull.volume*1e6:8.0f} cm3  prims {sum(fit_v for fit_v in [0])}', len(shapes), f'cost {cost*1e6:8.0f}', file=sys.stderr)
    out.setdefault(link, []).extend([dict(s, src=mesh) for s in shapes])
json.dump(out, open(HERE / 'shapes.json', 'w'), indent=1)
