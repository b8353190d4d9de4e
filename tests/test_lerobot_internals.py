"""Each hook of `lerobot_internals` against the installed LeRobot: what it reaches still exists, and is still
called the way the hook relies on. A LeRobot upgrade that moves one fails here, naming it (the behaviour behind
each hook is tested where it is used: embeddings in test_ood, training in test_training, the writer's resume in
test_takeover_loop)."""

import inspect

import numpy as np
from lerobot.datasets import dataset_metadata
from lerobot.policies.diffusion.modeling_diffusion import DiffusionConditionalUnet1d, DiffusionModel, DiffusionPolicy
from lerobot.scripts import lerobot_train

from lerobot_rtot import lerobot_internals


def test_the_diffusion_policys_conditioning_and_observation_history_are_where_the_hooks_read_them():
    assert list(inspect.signature(DiffusionModel._prepare_global_conditioning).parameters) == ["self", "batch"]
    assert "self._queues = {" in inspect.getsource(DiffusionPolicy.reset)
    assert "self._queues" in inspect.getsource(DiffusionPolicy.select_action)


def test_the_denoiser_samples_chunks_from_a_given_noise_and_generator():
    """The policy's own failure scores (ood/policy_scores.py) sample chunks through it and re-noise them."""
    assert {"batch_size", "global_cond", "generator", "noise"} <= set(
        inspect.signature(DiffusionModel.conditional_sample).parameters)
    init = inspect.getsource(DiffusionModel.__init__)
    assert "self.unet = " in init and "self.noise_scheduler = " in init
    assert "self.diffusion = DiffusionModel(" in inspect.getsource(DiffusionPolicy.__init__)


def test_the_policy_plans_through_the_denoisers_sampler_which_watch_plans_wraps():
    """`plan_loss` reads the chunk the policy plans: `generate_actions` samples it through the instance's
    `conditional_sample`, its conditioning passed by keyword."""
    assert "self.conditional_sample(batch_size, global_cond=global_cond" in inspect.getsource(
        DiffusionModel.generate_actions)


def test_the_unet_runs_its_mid_modules_on_the_way_down_where_mid_block_features_read_them():
    """`unet_mid` (ood/policy_features.py) reads the output of the U-Net's last mid module during its forward."""
    forward = inspect.getsource(DiffusionConditionalUnet1d.forward)
    assert "for mid_module in self.mid_modules:" in forward and "x = mid_module(x, global_feature)" in forward


def test_a_frames_bytes_are_counted_by_its_arrays():
    small = lerobot_internals.frame_bytes({"observation.state": np.zeros(8, np.float32), "task": "t"})
    large = lerobot_internals.frame_bytes({"observation.state": np.zeros(8, np.float32), "task": "t",
                                           "observation.images.ee_cam": np.zeros((96, 96, 3), np.uint8)})
    assert 32 <= small < large and large - small >= 96 * 96 * 3


def test_lerobots_trainer_gets_its_datasets_through_the_hook_and_runs_unwrapped():
    assert "make_train_eval_datasets(" in inspect.getsource(lerobot_train.train.__wrapped__)
    original = lerobot_train.make_train_eval_datasets
    with lerobot_internals.training_datasets(lambda cfg, train, evaluation: (train, evaluation)):
        assert lerobot_train.make_train_eval_datasets is not original
    assert lerobot_train.make_train_eval_datasets is original
    assert next(iter(inspect.signature(lerobot_train.train.__wrapped__).parameters)) == "cfg"


def test_a_resume_reads_the_episodes_through_the_hook():
    assert "load_episodes(" in inspect.getsource(dataset_metadata.LeRobotDatasetMetadata)
    with lerobot_internals.episodes_loaded_by(len):
        assert dataset_metadata.load_episodes is len
    assert dataset_metadata.load_episodes is not len
