"""MuJoCo stand-ins for the paper's three tasks, driven by a 6-D end-effector twist plus a gripper command."""

from .embodiments import EMBODIMENTS, MotionLimits
from .tasks import TASKS, TaskScore, make_task
from .trials import trial_configs
from .world import ACTION_DIM, CAMERAS, Observation, SimWorld

__all__ = ["ACTION_DIM", "CAMERAS", "EMBODIMENTS", "TASKS", "MotionLimits", "Observation", "SimWorld", "TaskScore",
           "make_task", "trial_configs"]
