"""What every simulated task provides: a scene, seeded initial conditions, a score, and a scripted expert."""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..embodiments import MotionLimits
from ..mjcf import Fragment
from ..tools import Tool

if TYPE_CHECKING:
    from ..world import SimWorld

TrialConfig = dict[str, float]
# rad/s: a rate component below this is sent as zero, as a teleop device's deadband does. Without it a top-down
# expert's wx, wy are the soft weld's contact jitter (±0.008 rad/s), which min-max normalization makes noise
# spanning [-1, 1] in two of seven action dimensions.
RATE_DEADBAND = 0.02


@dataclass
class TaskScore:
    score: float  # the paper's figure: 0/1 for pen, 0..1 for trousers, grams for rice
    success: bool
    details: dict[str, Any] = field(default_factory=dict)


class Expert(abc.ABC):
    """Scripted teleoperator: reads privileged state, outputs only a 6-D twist and a gripper command.

    Experts decide their phase from the current state each tick, so one built mid-episode (e.g. to recover a
    failing policy) picks up from wherever the robot and objects are.
    """

    def __init__(self, world: SimWorld) -> None:
        self.world = world

    @abc.abstractmethod
    def act(self) -> np.ndarray:
        """(vx, vy, vz, wx, wy, wz, grip) for this tick."""

    @property
    @abc.abstractmethod
    def finished(self) -> bool:
        """One demonstration's worth of work is done (rice: one scoop cycle back at its start pose)."""

    def servo(self, pos, quat, grip: float, kp: float = 4.0, kr: float = 3.0) -> np.ndarray:
        """P-control of the tcp pose, expressed as the twist a teleoperator would send."""
        from ..geometry import rotvec_between

        robot = self.world.robot
        v = kp * (np.asarray(pos, float) - robot.tcp_pos())
        w = kr * rotvec_between(quat, robot.tcp_quat())
        lim = robot.limits  # a teleop device saturates the same way
        v, w = lim.clamp(v, w)
        w[np.abs(w) < RATE_DEADBAND] = 0.0
        return np.concatenate([v, w, [grip]])


class Task(abc.ABC):
    name: ClassVar[str]
    tool: ClassVar[Tool]
    episode_s: ClassVar[float]  # evaluation horizon
    option: ClassVar[str]  # the <option> element: integrator, solver and timestep suit the material
    size: ClassVar[str] = ""
    # names of `env_state`'s entries (`observation.environment_state`), `.pos`-suffixed as LeRobot expects
    env_state_names: ClassVar[tuple[str, ...]]
    # raised whenever what the task records changes (its expert's motions, its environment state), so an
    # experiment collects its demonstrations again (and redoes what it trained on them) instead of taking the
    # old ones from its cache
    revision: ClassVar[int] = 0
    # raised whenever what its expert does from a mid-task state changes but its demonstrations (which start at
    # the start pose) do not: that is what a simulated operator drives in a takeover, so an experiment redoes its
    # takeover rounds and what it trained on them, and keeps its demonstrations and π_I
    recovery_revision: ClassVar[int] = 0
    # the progress at which every scored part of the trial is done (what is left, such as lifting away, changes no
    # score); None where more is always better (grams of rice)
    progress_done: ClassVar[float | None] = None
    # a fall in progress this small is no setback a person would take over for (a few grains off the scoop)
    setback_tolerance: ClassVar[float] = 0.0
    # seconds without progress after which a person watching calls the policy stuck (the simulated operator's
    # default patience): well past the longest its own expert goes without progress, so a policy a little slower
    # than the expert is not taken over mid-motion (tests/test_tasks.py checks the margin)
    patience_s: ClassVar[float] = 6.0

    def limits(self) -> MotionLimits:
        """Velocity and workspace limits that suit the task (a teleoperator's device would enforce the same)."""
        return MotionLimits()

    @abc.abstractmethod
    def fragment(self, grasp_body: str) -> Fragment:
        """Objects and the scene camera; `grasp_body` is the robot body grasped objects attach to."""

    @abc.abstractmethod
    def sample_config(self, rng: np.random.Generator) -> TrialConfig: ...

    @abc.abstractmethod
    def reset(self, world: SimWorld, config: TrialConfig) -> None:
        """Place objects and the robot for `config`, and clear the score monitors."""

    def bind(self, world: SimWorld) -> None:
        """Look up ids once the model is compiled."""

    def before_step(self, world: SimWorld, grip: float) -> None:
        """Hook run before the physics of a tick (the trousers attach cloth to a closing gripper here)."""

    def after_step(self, world: SimWorld) -> None:
        """Per-tick monitoring for criteria that depend on history (drops, stable grasps)."""

    @abc.abstractmethod
    def evaluate(self, world: SimWorld) -> TaskScore: ...

    @abc.abstractmethod
    def env_state(self, world: SimWorld) -> np.ndarray:
        """The privileged object state a state-based policy observes, in the order of `env_state_names`:
        what a camera would have to show it (objects' poses, the material's whereabouts)."""

    @abc.abstractmethod
    def progress(self, world: SimWorld) -> float:
        """How far the trial has come, a number that only falls when something goes wrong (a drop, a spill):
        the simulated operator watches it to decide when to take over and when it has recovered."""

    def is_done(self, world: SimWorld) -> bool:
        """The trial's outcome can no longer change (a rollout may stop early)."""
        return False

    def holds(self, world: SimWorld) -> bool | None:
        """Whether the tool holds what the task moves (None: it cannot let go of it, as a spoon): a closed gripper
        that holds nothing is an empty grasp."""
        return None

    @abc.abstractmethod
    def expert(self, world: SimWorld) -> Expert: ...
