"""Running a controller (expert or policy) for one trial and collecting what happened."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .tasks import TaskScore, TrialConfig
from .world import Observation, SimWorld

Controller = Callable[[Observation], np.ndarray]


@dataclass
class EpisodeResult:
    config: TrialConfig
    score: TaskScore
    ticks: int
    frames: list[dict[str, np.ndarray]] = field(default_factory=list)


def run_episode(world: SimWorld, config: TrialConfig, controller: Controller | None = None,
                keep_frames: bool = False, until_finished: bool = False) -> EpisodeResult:
    """One trial from `config` for the task's horizon, or until the outcome is settled.

    Without a controller the task's expert drives. `until_finished` stops once the expert reports its
    demonstration done (rice: one scoop) instead of at the evaluation horizon.
    """
    obs = world.reset(config)
    expert = world.expert() if controller is None else None
    frames = [obs.images] if keep_frames else []
    for _ in range(world.max_ticks):
        world.step(expert.act() if expert is not None else controller(obs))
        obs = world.observe(render=keep_frames or controller is not None)
        if keep_frames:
            frames.append(obs.images)
        if (until_finished and expert is not None and expert.finished) or (not until_finished and world.is_done()):
            break
    return EpisodeResult(dict(config), world.evaluate(), world.tick, frames)
