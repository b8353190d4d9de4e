"""MuJoCo stand-ins for the paper's three tasks, driven by a 6-D end-effector twist plus a gripper command.

The names here load on first use (`lazy.py`): `sim.features` (the state, action and camera names a config
checks against) costs nothing, and MuJoCo is imported only with the world, the tasks or the embodiments.
"""

from ..lazy import exports

_WHERE = {"ACTION_DIM": ".world", "Observation": ".world", "SimWorld": ".world", "CAMERAS": ".features",
          "EMBODIMENTS": ".embodiments", "MotionLimits": ".embodiments", "TASKS": ".tasks", "TaskScore": ".tasks",
          "make_task": ".tasks", "trial_configs": ".trials"}
__all__ = sorted(_WHERE)
__getattr__ = exports(__name__, _WHERE)
