"""Reach a mark on the table: the least a task is (a scene, seeded trials, a score, progress and an expert)."""

from __future__ import annotations

import numpy as np

from lerobot_rtot.sim import geometry as geo
from lerobot_rtot.sim.mjcf import Fragment
from lerobot_rtot.sim.tasks.base import Expert, Task, TaskScore, TrialConfig
from lerobot_rtot.sim.tools import GRIPPER

HOVER = 0.1  # m above the mark
REACHED = 0.01  # m


class ReachMark(Task):
    name = "reach_mark"
    tool = GRIPPER
    episode_s = 6.0
    option = '<option timestep="0.002" integrator="implicitfast"/>'
    env_state_names = ("mark.x.pos", "mark.y.pos")
    progress_done = 1.0

    def fragment(self, grasp_body: str) -> Fragment:
        return Fragment(worldbody="""
    <camera name="scene_cam" pos="0 -0.42 0.45" xyaxes="1 0 0 0 0.73 0.683" fovy="50"/>
    <body name="mark" mocap="true"><geom type="cylinder" size="0.01 0.0005" rgba=".9 .1 .1 1" contype="0"
      conaffinity="0"/></body>""")

    def bind(self, world) -> None:
        self.mocap = world.model.body("mark").mocapid[0]

    def sample_config(self, rng: np.random.Generator) -> TrialConfig:
        x, y = rng.uniform([-0.1, -0.1], [0.1, 0.1])
        return {"mark_x": float(x), "mark_y": float(y)}

    def reset(self, world, config: TrialConfig) -> None:
        world.data.mocap_pos[self.mocap] = [config["mark_x"], config["mark_y"], 0.0005]
        world.robot.place(np.array([0.0, -0.05, 0.25]), geo.yaw_down(0.0), grip=0.0)
        world.robot.reset_command()

    def target(self, world) -> np.ndarray:
        return world.data.mocap_pos[self.mocap] + [0.0, 0.0, HOVER]

    def reached(self, world) -> bool:
        return bool(np.linalg.norm(world.robot.tcp_pos() - self.target(world)) < REACHED)

    def evaluate(self, world) -> TaskScore:
        return TaskScore(float(self.reached(world)), self.reached(world))

    def env_state(self, world) -> np.ndarray:
        return world.data.mocap_pos[self.mocap][:2].copy()

    def progress(self, world) -> float:
        return float(self.reached(world))

    def is_done(self, world) -> bool:
        return self.reached(world)

    def expert(self, world) -> Expert:
        return ReachExpert(world, self)


class ReachExpert(Expert):
    def __init__(self, world, task: ReachMark) -> None:
        super().__init__(world)
        self.task = task

    @property
    def finished(self) -> bool:
        return self.task.reached(self.world)

    def act(self) -> np.ndarray:
        return self.servo(self.task.target(self.world), geo.yaw_down(0.0), 0.0)
