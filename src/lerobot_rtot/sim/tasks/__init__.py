"""The three tasks of the paper, by name."""

from .base import Expert, Task, TaskScore, TrialConfig
from .pen_in_box import PenInBox
from .rice_scoop import RiceScoop
from .trousers_fold import TrousersFold

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (PenInBox, TrousersFold, RiceScoop)}


def make_task(name: str) -> Task:
    try:
        return TASKS[name]()
    except KeyError:
        raise ValueError(f"unknown task {name!r}; choose one of {sorted(TASKS)}") from None


__all__ = ["TASKS", "Expert", "Task", "TaskScore", "TrialConfig", "make_task"]
