"""A task's scene, by name."""

from ...choices import pick
from ..catalog import TASKS
from .base import Task


def make_task(name: str) -> Task:
    return pick("task", name, TASKS)()
