"""`--env.type=rtot_sim` for `lerobot-eval` (and `lerobot-train --env...` evaluation)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from ..sim.features import ACTION_NAMES, state_names
from ..sim.options import SceneOptions
from .registration import NAMESPACE, gym_id, register_envs


@EnvConfig.register_subclass("rtot_sim")
@dataclass
class RtotSimEnvConfig(SceneOptions, EnvConfig):
    """One of the three tasks (`SceneOptions`); `trial_split=paper|extended` evaluates on the fixed trial list, in
    order."""

    trial_split: str | None = "paper"  # the fixed trial list: paper (10), extended (50) or train
    episode_length: int | None = None  # ticks; default: the task's horizon (rice: 45 s)
    features: dict[str, PolicyFeature] = field(default_factory=dict)  # derived from the fields above
    features_map: dict[str, str] = field(default_factory=dict)  # derived: env keys -> policy keys

    def __post_init__(self) -> None:
        self.check_sim_options("--env.")
        self.features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(len(ACTION_NAMES),)),
                         "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(len(state_names(self.state)),))}
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE}
        if self.env_state:
            from ..sim.tasks import TASKS  # the simulator loads when a config is made, not at registration

            n = len(TASKS[self.task].env_state_names)
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(n,))
            self.features_map["environment_state"] = OBS_ENV_STATE
        for cam in self.camera_names:
            self.features[f"pixels/{cam}"] = PolicyFeature(type=FeatureType.VISUAL,
                                                           shape=(self.image_size, self.image_size, 3))
            self.features_map[f"pixels/{cam}"] = f"{OBS_IMAGES}.{cam}"

    @property
    def package_name(self) -> str:
        return NAMESPACE

    @property
    def gym_id(self) -> str:
        register_envs()
        return gym_id(self.task)

    @property
    def max_episode_steps(self) -> int:
        """--env.episode_length, or the task's horizon at --env.fps: gym.make wraps the env in the TimeLimit
        whose `_max_episode_steps` lerobot-eval reads."""
        from ..sim.tasks import TASKS

        return self.episode_length or round(TASKS[self.task].episode_s * self.fps)

    @property
    def gym_kwargs(self) -> dict:
        return {"embodiment": self.embodiment, "cameras": tuple(self.camera_names), "image_size": self.image_size,
                "fps": self.fps, "max_episode_steps": self.max_episode_steps, "trial_split": self.trial_split,
                "state": self.state, "env_state": self.env_state}

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        """Like the base class, but each sub-env takes its own slice of the trial list."""
        import gymnasium as gym

        def maker(i: int):
            return lambda: gym.make(self.gym_id, disable_env_checker=True, trial_start=i, trial_stride=n_envs,
                                    **self.gym_kwargs)

        cls = gym.vector.AsyncVectorEnv if (use_async_envs and n_envs > 1) else gym.vector.SyncVectorEnv
        kwargs = {"context": "forkserver"} if cls is gym.vector.AsyncVectorEnv else {}
        vec = cls([maker(i) for i in range(n_envs)], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **kwargs)
        return {self.type: {0: vec}}
