import json
import pathlib
HERE = pathlib.Path(__file__).resolve().parent
S = json.load(open(HERE / 'shapes.json'))
f = lambda xs: ' '.join(f'{x:.6g}' if abs(x) > 1e-9 else '0' for x in xs)
# (name, type, parent, child, xyz, axis, lower, upper, effort, velocity)
J = [
    ('torso_lift_joint', 'prismatic', 'base_link', 'torso_lift_link', (-0.086875, 0, 0.37743), (0, 0, 1), 0, 0.38615, 450, 0.1),
    ('shoulder_pan_joint', 'revolute', 'torso_lift_link', 'shoulder_pan_link', (0.119525, 0, 0.34858), (0, 0, 1), -1.6056, 1.6056, 33.82, 1.256),
    ('shoulder_lift_joint', 'revolute', 'shoulder_pan_link', 'shoulder_lift_link', (0.117, 0, 0.06), (0, 1, 0), -1.221, 1.518, 131.76, 1.454),
    ('upperarm_roll_joint', 'continuous', 'shoulder_lift_link', 'upperarm_roll_link', (0.219, 0, 0), (1, 0, 0), None, None, 76.94, 1.571),
    ('elbow_flex_joint', 'revolute', 'upperarm_roll_link', 'elbow_flex_link', (0.133, 0, 0), (0, 1, 0), -2.251, 2.251, 66.18, 1.521),
    ('forearm_roll_joint', 'continuous', 'elbow_flex_link', 'forearm_roll_link', (0.197, 0, 0), (1, 0, 0), None, None, 29.35, 1.571),
    ('wrist_flex_joint', 'revolute', 'forearm_roll_link', 'wrist_flex_link', (0.1245, 0, 0), (0, 1, 0), -2.16, 2.16, 25.7, 2.268),
    ('wrist_roll_joint', 'continuous', 'wrist_flex_link', 'wrist_roll_link', (0.1385, 0, 0), (1, 0, 0), None, None, 7.36, 2.268),
    ('gripper_axis', 'fixed', 'wrist_roll_link', 'gripper_link', (0.16645, 0, 0), None, None, None, None, None),
    ('gripper_tip_joint', 'fixed', 'gripper_link', 'gripper_tip_link', (0.031, 0, 0), None, None, None, None, None),
]
links = ['base_link'] + [j[3] for j in J]
o = ['<?xml version="1.0"?>',
     '<!-- affpddl\'s own description of the Fetch mobile manipulator (base, torso, 7-DOF arm, gripper).',
     '     Kinematics: the published joint origins, axes and limits (docs/../notes geometry.md).',
     '     Collision geometry: simplified primitives (boxes and cylinders), each fitted by a script to the convex',
     '     hull of a slab of the corresponding manufacturer collision mesh plus a 1 mm margin, so that every',
     '     primitive set covers the real link (conservative).  Fingers are fixed closed, as in the reference',
     '     model.  gripper_link is the grasp centre between the finger pads; gripper_tip_link is the fingertip',
     '     (0.031 m further along x).  No visual geometry and no inertia: this file serves kinematics and',
     '     collision checking only. -->',
     '<robot name="fetch">']
for ln in links:
    shapes = S.get(ln, [])
    if not shapes:
        o.append(f'  <link name="{ln}"/>'); continue
    o.append(f'  <link name="{ln}">')
    for s in shapes:
        g = (f'<box size="{f(s["size"])}"/>' if s['type'] == 'box'
             else f'<cylinder radius="{s["radius"]:.6g}" length="{s["length"]:.6g}"/>')
        o.append(f'    <collision><origin xyz="{f(s["xyz"])}" rpy="{f(s["rpy"])}"/><geometry>{g}</geometry></collision>'
                 f'  <!-- covers {s["src"].replace("_collision", "")} -->')
    o.append('  </link>')
for (n, t, p, c, xyz, ax, lo, hi, eff, vel) in J:
    o.append(f'  <joint name="{n}" type="{t}">')
    o.append(f'    <parent link="{p}"/><child link="{c}"/><origin xyz="{f(xyz)}" rpy="0 0 0"/>')
    if ax:
        o.append(f'    <axis xyz="{f(ax)}"/>')
        if lo is None:
            o.append(f'    <limit effort="{eff}" velocity="{vel}"/>')
        else:
            o.append(f'    <limit lower="{lo}" upper="{hi}" effort="{eff}" velocity="{vel}"/>')
    o.append('  </joint>')
o.append('</robot>')
OUT = HERE.parents[1] / 'affpddl' / 'semattach' / 'data' / 'fetch.urdf'
OUT.parent.mkdir(parents=True, exist_ok=True)
OUT.write_text('\n'.join(o) + '\n')
