"""What the package knows of each task without loading its scene: the name a config checks, the instruction every
frame is recorded with, its gymnasium id, and how the paper scored it and what it published. The scene, its
score and its expert are the task's class in `sim/tasks/`, registered under the same name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..choices import pick


@dataclass(frozen=True)
class TaskFacts:
    name: str
    instruction: str  # the language instruction of every frame (LeRobot's `task`)
    gym_id: str  # registered as lerobot_rtot/<gym_id>
    grams: bool  # scored in grams of rice moved (else an aggregate score in 0..1, reported in %)
    # the paper's table (10 trials each) per policy: (mean, std) grams, or per camera a score in %
    paper: dict[str, Any]


TASK_FACTS: dict[str, TaskFacts] = {f.name: f for f in (
    TaskFacts("pen_in_box", "Put the pen into the box.", "PenInBox-v0", grams=False, paper={
        "ee_cam": {"π_I^20": 30, "π_I^40": 60, "π_IT^a": 100, "π_I^60": 60, "π_IT^b": 90},
        "scene_cam": {"π_I^20": 40, "π_I^40": 40, "π_IT^a": 90, "π_I^60": 70, "π_IT^b": 100}}),
    TaskFacts("trousers_fold", "Fold both trouser legs over the waist.", "TrousersFold-v0", grams=False, paper={
        "ee_cam": {"π_I^20": 30, "π_I^40": 57.5, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 82.5},
        "scene_cam": {"π_I^20": 30, "π_I^40": 45, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 80}}),
    TaskFacts("rice_scoop", "Scoop rice from the full bowl into the empty bowl.", "RiceScoop-v0", grams=True, paper={
        "π_I^20": (4.0, 4.0), "π_I^40": (19.8, 12.9), "π_IT^a": (35.4, 11.0), "π_I^60": (41.0, 13.5),
        "π_IT^b": (49.2, 9.4)}),
)}


def task_facts(name: str) -> TaskFacts:
    return pick("task", name, TASK_FACTS)
