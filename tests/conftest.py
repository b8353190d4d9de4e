import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

from pathlib import Path

import pytest

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.recording.demos import RecordedEpisode, record_expert_demos
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.sim import SimWorld, trial_configs
from lerobot_rtot.threads import forbid_realtime
from lerobot_rtot.training.presets import train_policy


@pytest.fixture(scope="module")
def worlds():
    """One world per (task, embodiment), built lazily and shared within a test module (models are costly)."""
    made: dict[tuple[str, str, int], SimWorld] = {}

    def get(task: str, embodiment: str = "floating", image_size: int = 64) -> SimWorld:
        key = (task, embodiment, image_size)
        if key not in made:
            made[key] = SimWorld(task, embodiment, image_size=image_size)
        return made[key]

    yield get
    for w in made.values():
        w.close()


@pytest.fixture
def paper_trial():
    return lambda task, i=0: trial_configs(task, "paper")[i]


@pytest.fixture(scope="session")
def pen_demos(tmp_path_factory) -> tuple[RtotSimConfig, Path, list[RecordedEpisode]]:
    """Three pen-in-box expert demos (64 px cameras, the default state): the robot, the root, what was recorded."""
    root = tmp_path_factory.mktemp("demos") / "pen"
    cfg = RtotSimConfig(id="t_pen", task="pen_in_box", image_size=64)
    return cfg, root, record_expert_demos(cfg, "local/t_pen", root, episodes=3)


@pytest.fixture(scope="session")
def pen_policy(pen_demos) -> Path:
    """The suite's one camera policy for the simulated robot: the tiny preset on `pen_demos`, by lerobot-train."""
    _, root, _ = pen_demos
    return train_policy(DatasetRef("local/t_pen", root), root.parent / "train", "tiny", tool="lerobot-train")


# As root, LeRobot's default video encoder (libsvtav1) turns the thread that encodes real-time for good, and
# every process the suite starts afterwards with it (threads.forbid_realtime): this process never may.
forbid_realtime()
