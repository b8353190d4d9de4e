"""What a task declares of itself without loading its scene: the name a config checks, the instruction every frame
is recorded with, its gymnasium id, how its score reads, what the paper published, and where its class is. Each task
folder's `__init__.py` declares its `FACTS` with these; `sim/catalog.py` collects them."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .base import Task


@dataclass(frozen=True)
class ScoreUnit:
    """How a task's score reads, so a report, a plot and a diagnosis write any task's score one way: a success
    rate in 0..1 shown in %, grams of rice with their spread, or what a new task scores."""

    heading: str  # what the report's score table holds
    axis: str  # a plot's label for the score, e.g. "success [%]"
    scale: float  # shown = scale × score
    symbol: str  # written after a number
    difference: str  # what a difference of two scores is counted in
    decimals: int
    spread: bool  # a mean is written with its standard deviation
    top: float | None  # the best score (a colour scale's top); None: open-ended
    cell: str  # the format of one trial's score in a grid

    def number(self, score: float, signed: bool = False, exact: bool = False) -> str:
        """`score` shown, without its symbol; `exact`: as many digits as it has (the paper's numbers)."""
        return format(self.scale * score, ("+" if signed else "") + ("g" if exact else f".{self.decimals}f"))

    def fmt(self, mean: float, std: float | None = None, exact: bool = False) -> str:
        spread = f" ± {self.number(std, exact=exact)}" if self.spread and std is not None else ""
        return f"{self.number(mean, exact=exact)}{spread} {self.symbol}"


SUCCESS = ScoreUnit("aggregate score", "success", scale=100.0, symbol="%", difference="points", decimals=0,
                    spread=False, top=1.0, cell=".2g")
GRAMS = ScoreUnit("grams of rice, mean ± std", "grams", scale=1.0, symbol="g", difference="grams", decimals=1,
                  spread=True, top=None, cell=".0f")


@dataclass(frozen=True)
class TaskFacts:
    name: str
    instruction: str  # the language instruction of every frame (LeRobot's `task`)
    gym_id: str  # registered as lerobot_rtot/<gym_id>
    score: ScoreUnit
    # the paper's tables (10 trials each), per camera it evaluated, per policy: (mean, std | None) in score units
    paper: dict[str, dict[str, tuple[float, float | None]]]
    entry_point: str  # "<module>:<Task subclass>", imported on first use (its scene loads MuJoCo), as gymnasium's

    def task_class(self) -> type[Task]:
        return task_class(self.entry_point, self.name)


@cache
def task_class(entry_point: str, name: str) -> type[Task]:
    module, _, attr = entry_point.partition(":")
    cls = getattr(importlib.import_module(module), attr)
    if cls.name != name:
        raise ValueError(f"{entry_point} is the task {cls.name!r}, but its facts name it {name!r}: give both one name")
    return cls


def percent(table: dict[str, float]) -> dict[str, tuple[float, None]]:
    """A paper table of success rates in % as scores in 0..1."""
    return {policy: (value / 100, None) for policy, value in table.items()}
