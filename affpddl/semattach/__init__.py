"""Semantic attachments: geometric predicates and relations evaluated on the scene.

    interface.py   the planner's one attachment interface (evaluate / sample), the backend a task needs
    backend.py     the built-in evaluators of affpddl.model.registry over one scene (GeometricBackend)
    kinematics/    the robot model: FK, IK (one DLS kernel), its collision model
    world.py       the scene's collision world (solids.py, meshes.py, resting.py)
    motions.py     the motion model: strokes, and arm motions (plan / execute)
    hand.py        what the gripper holds, how, and the collision model that follows
    tooluse.py     the Augment operator on the scene: prototype.py, shapes/, judge.py, grasps.py, gripper.py

docs/architecture.md has each module's question.  `import affpddl.semattach` loads nothing heavy.
"""
