"""The three tasks of the paper, by name."""

from ...choices import pick
from .base import Expert, Task, TaskScore, TrialConfig
from .pen_in_box import PenInBox
from .rice_scoop import RiceScoop
from .trousers_fold import TrousersFold

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (PenInBox, TrousersFold, RiceScoop)}


def make_task(name: str) -> Task:
    return pick("task", name, TASKS)()


__all__ = ["TASKS", "Expert", "Task", "TaskScore", "TrialConfig", "make_task"]
