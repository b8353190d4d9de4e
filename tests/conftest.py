import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import pytest

from lerobot_rtot.sim import SimWorld, trial_configs
from lerobot_rtot.threads import forbid_realtime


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


# As root, LeRobot's default video encoder (libsvtav1) turns the thread that encodes real-time for good, and
# every process the suite starts afterwards with it (threads.forbid_realtime): this process never may.
forbid_realtime()
