"""The flag groups of the commands that run fixed sim trials, named as `lerobot-eval` names them:
`--env.task`, `--env.embodiment`, `--env.trial_split`, `--env.image_size`, `--eval.n_episodes`."""

from dataclasses import dataclass

from ..sim.options import WorldOptions


@dataclass
class TrialEnv(WorldOptions):
    trial_split: str = "paper"  # the fixed trial list: paper (10), extended (50) or train

    def __post_init__(self) -> None:
        self.check_sim_options("--env.")


@dataclass
class TrialRun:
    n_episodes: int = 10  # trials, from the first of the split

    def __post_init__(self) -> None:
        if self.n_episodes < 1:
            raise ValueError(f"--eval.n_episodes={self.n_episodes}: run at least one trial")
