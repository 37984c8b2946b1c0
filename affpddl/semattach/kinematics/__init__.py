"""The robot: its model (a URDF in Pinocchio, the arm chain on a fixed base), forward kinematics, inverse
kinematics and the collision model of the arm, what it holds and the scene's fixed obstacles.

    robot       RobotModel: configurations, fk, jacobian, ik, obstacles, attach/detach, in_collision
    dls         the damped-least-squares iteration every IK runs (one function; compiled where _ik.c is built,
                the Python loop on Pinocchio otherwise), and a Memo of its runs
    chain       the arm's joints packed for the compiled kernel (_ik.c)
    ik          Solver: seeded, collision-aware IK with free rotations, the Augment operator's and the reach checks'
    collisions  PairScreen (which collision pairs can touch), the collision data solvers share; `coal`
    broadphase  PairScreen's candidates computed by the compiled kernel, at any number of pairs
    frames      small rigid transforms (4x4) and their Pinocchio and coal forms
    urdf        loading a URDF, URDFError
"""

from .collisions import PairScreen, coal
from .robot import (BUILT_IN, FETCH_ARM, FETCH_EE, FETCH_TIP, FETCH_URDF, IKResult, RobotModel, boxes_from_scene,
                    pose_matrix)
from .urdf import URDFError

__all__ = ["BUILT_IN", "FETCH_ARM", "FETCH_EE", "FETCH_TIP", "FETCH_URDF", "IKResult", "PairScreen", "RobotModel",
           "URDFError", "boxes_from_scene", "coal", "pose_matrix"]
