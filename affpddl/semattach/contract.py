"""The contract between a domain and the built-in geometric evaluators: the dispositions they read from the
planner's predicted state (affpddl.model.state), and the stroke modes.

What the evaluators read from the planner's predicted state (the contract
between a domain and these evaluators; domains/tooluse.pddl follows it):

- `(o, pose)`: where body o is: a region's name (its centre, at o's resting
  height and orientation) or a pose this backend sampled (`o@x,y`); absent:
  the scene's initial pose.
- `(r, eeconfig)` with `(t, boundedness) = true`: the robot holds t as a tool
  (affordance inheritance): t is the last link of the chain, every reach check
  uses it.  `(o, boundedness) = true` without eeconfig: o is held (picked up).

The end effector is the gripper or the held tool.  Contact modes: a flat end
pushes (the contact on the object's side facing the robot, pushing away from
the robot base), a hook pulls (the contact behind the object, pulling toward
the robot base); the bare gripper pushes with its fingertips and grasps.
Engage frames are horizontal: x is the direction of motion, rotation about it
is free.  Every answer is memoised by the geometric situation it depends on.
"""

POSE, EECONFIG, BOUNDEDNESS, TRUE = "pose", "eeconfig", "boundedness", "true"
PUSH, PULL, GRASP = "push", "pull", "grasp"
CONTACT = {PUSH: "flat-end", PULL: "hook"}  # the prototype's contact requirement per mode
CONTACT_EVALUATOR = {"flat-end": "has-flat-end", "hook": "has-hook"}  # the evaluator that asks for each contact
