"""What the package knows of each task without loading its scene: the name a config checks, the instruction every
frame is recorded with, its gymnasium id, and how the paper scored it and what it published. The scene, its
score and its expert are the task's class in `sim/tasks/`, registered under the same name."""

from __future__ import annotations

from dataclasses import dataclass

from ..choices import pick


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


def _percent(table: dict[str, float]) -> dict[str, tuple[float, None]]:
    """A paper table of success rates in % as scores in 0..1."""
    return {policy: (value / 100, None) for policy, value in table.items()}


TASK_FACTS: dict[str, TaskFacts] = {f.name: f for f in (
    TaskFacts("pen_in_box", "Put the pen into the box.", "PenInBox-v0", SUCCESS, paper={
        "ee_cam": _percent({"π_I^20": 30, "π_I^40": 60, "π_IT^a": 100, "π_I^60": 60, "π_IT^b": 90}),
        "scene_cam": _percent({"π_I^20": 40, "π_I^40": 40, "π_IT^a": 90, "π_I^60": 70, "π_IT^b": 100})}),
    TaskFacts("trousers_fold", "Fold both trouser legs over the waist.", "TrousersFold-v0", SUCCESS, paper={
        "ee_cam": _percent({"π_I^20": 30, "π_I^40": 57.5, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 82.5}),
        "scene_cam": _percent({"π_I^20": 30, "π_I^40": 45, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 80})}),
    # the paper ran rice with the end-effector camera alone
    TaskFacts("rice_scoop", "Scoop rice from the full bowl into the empty bowl.", "RiceScoop-v0", GRAMS, paper={
        "ee_cam": {"π_I^20": (4.0, 4.0), "π_I^40": (19.8, 12.9), "π_IT^a": (35.4, 11.0), "π_I^60": (41.0, 13.5),
                   "π_IT^b": (49.2, 9.4)}}),
)}


def task_facts(name: str) -> TaskFacts:
    return pick("task", name, TASK_FACTS)
