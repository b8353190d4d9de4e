"""The flag groups of the commands that run fixed sim trials, named as `lerobot-eval` names them:
`--env.task`, `--env.embodiment`, `--env.trial_split`, `--env.image_size`, `--eval.n_episodes`."""

from dataclasses import dataclass

from ..sim.options import check_sim_options


@dataclass
class TrialEnv:
    task: str = "pen_in_box"  # pen_in_box, trousers_fold or rice_scoop
    embodiment: str = "floating"  # floating (a gripper alone) or panda
    trial_split: str = "paper"  # the fixed trial list: paper (10), extended (50) or train
    image_size: int = 96  # square camera images, pixels

    def __post_init__(self) -> None:
        check_sim_options("--env.", self.task, embodiment=self.embodiment, trial_split=self.trial_split)


@dataclass
class TrialRun:
    n_episodes: int = 10  # trials, from the first of the split

    def __post_init__(self) -> None:
        if self.n_episodes < 1:
            raise ValueError(f"--eval.n_episodes={self.n_episodes}: run at least one trial")
