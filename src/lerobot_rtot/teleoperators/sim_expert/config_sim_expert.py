from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("rtot_sim_expert")
@dataclass
class SimExpertConfig(TeleoperatorConfig):
    """The task's scripted expert as a teleoperator of the `rtot_sim` robot with the same `id`."""

    robot_id: str | None = None  # the --robot.id of the rtot_sim robot it drives
