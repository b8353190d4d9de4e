"""Training on merged takeover data: plain lerobot-train, rtot-train, and context masking that really masks."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.configs.types import FeatureType
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.policies import get_policy_class, make_pre_post_processors
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.factory import make_policy

from lerobot_rtot.datasets import DatasetRef, merge
from lerobot_rtot.datasets.episode_stats import where_constant
from lerobot_rtot.datasets.frame_table import FrameTable
from lerobot_rtot.training import TakeoverTrainingData
from synthetic import CAM, make

TINY = Path(__file__).parents[1] / "configs" / "train" / "tiny.yaml"
BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
CONTEXT = 3  # context frames at the start of each takeover episode
ACTIONS = ("x.vel", "gripper.pos")


@pytest.fixture(scope="module")
def merged(tmp_path_factory) -> DatasetRef:
    base = tmp_path_factory.mktemp("train")
    initial = make(base / "initial", 1, [12, 14, 10], action_names=ACTIONS)  # a 1-D action loads as (horizon,)
    takeovers = make(base / "takeovers", 2, [9, 11], context=CONTEXT, source="takeover", action_names=ACTIONS)
    return merge([initial, takeovers], DatasetRef("local/merged", base / "merged"))


def tiny_diffusion(mask_padding: bool = True) -> DiffusionConfig:
    return DiffusionConfig(device="cpu", pretrained_backbone_weights=None, horizon=8, n_action_steps=4,
                           down_dims=(32, 64), diffusion_step_embed_dim=32, spatial_softmax_num_keypoints=8,
                           num_train_timesteps=20, do_mask_loss_for_padding=mask_padding)


def test_context_actions_are_marked_as_padding_exactly(merged):
    cfg = tiny_diffusion()
    deltas = resolve_delta_timestamps(cfg, merged.load().meta)
    ds = LeRobotDataset(merged.repo_id, root=merged.path, delta_timestamps=deltas)
    view = TakeoverTrainingData(ds, cfg.action_delta_indices)
    plain = TakeoverTrainingData(ds, cfg.action_delta_indices, mask_context=False)
    lengths = {0: 12, 1: 14, 2: 10, 3: 9, 4: 11}
    for k in range(len(ds)):
        item = view[k]
        tag, e, i = (int(v) for v in item["observation.state"][-1])
        frames = np.array(cfg.action_delta_indices) + i
        in_episode = (frames >= 0) & (frames < lengths[int(item["episode_index"])])
        expected = ~in_episode | ((tag == 2) & (np.clip(frames, 0, None) < CONTEXT))
        assert item["action_is_pad"].numpy().tolist() == expected.tolist(), (k, tag, e, i)
        assert plain[k]["action_is_pad"].numpy().tolist() == (~in_episode).tolist()


@pytest.mark.parametrize("episodes", [None, [0, 2]])
def test_frame_table_items_are_lerobots_items(tmp_path, episodes):
    """A camera-less dataset read from memory gives LeRobot's own items: every key, window and pad flag."""
    ref = make(tmp_path / "lowdim", 1, [12, 5, 9], context=2, camera=False, action_names=ACTIONS)
    cfg = tiny_diffusion()
    meta = ref.load().meta
    ds = LeRobotDataset(ref.repo_id, root=ref.path, episodes=episodes,
                        delta_timestamps=resolve_delta_timestamps(cfg, meta))
    table = FrameTable(ds)
    assert len(table) == len(ds) == (26 if episodes is None else 21)
    for k in range(len(ds)):
        want, got = ds[k], table[k]
        assert set(got) == set(want), k
        for key, value in want.items():
            if isinstance(value, torch.Tensor):
                torch.testing.assert_close(got[key], value, rtol=0, atol=0, equal_nan=True, msg=f"{k} {key}")
            else:
                assert got[key] == value, (k, key)
    with pytest.raises(ValueError, match="cameras"):
        FrameTable(make(tmp_path / "cam", 2, [4]).load())


class Blind(torch.nn.Module):
    """A denoiser that ignores its (noised) input: the loss then reads the actions only as targets."""

    def forward(self, x, timestep, global_cond=None):
        return torch.zeros_like(x)


def test_masking_removes_context_actions_from_the_diffusion_loss(merged):
    """As targets, context frames' actions change nothing in the masked loss, and do in the unmasked one.
    (Like LeRobot's padding, they still enter the denoiser's noised input; the mask is on the loss.)"""
    meta = merged.load().meta
    cfg = tiny_diffusion()
    cfg.prediction_type = "sample"  # the target is the action chunk itself
    ds = LeRobotDataset(merged.repo_id, root=merged.path, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    policy = make_policy(cfg, ds_meta=meta)
    policy.diffusion.unet = Blind()
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    takeover_start = int(np.flatnonzero(np.asarray(ds.hf_dataset.with_format("numpy")["episode_index"]) == 3)[0])
    picks = list(range(takeover_start, takeover_start + 6))  # samples whose chunks reach into context frames

    def loss(mask: bool, poison: bool) -> float:
        view = TakeoverTrainingData(ds, cfg.action_delta_indices, mask_context=mask)
        items = [view[k] for k in picks]
        batch = torch.utils.data.default_collate(items)
        if poison:  # the failing policy's actions, made absurd: only where they are context steps
            ctx = torch.stack([TakeoverTrainingData(ds, cfg.action_delta_indices)[k]["action_is_pad"] for k in picks])
            ctx &= ~torch.stack([TakeoverTrainingData(ds, cfg.action_delta_indices, mask_context=False)[k][
                "action_is_pad"] for k in picks])
            assert ctx.any()
            batch["action"][ctx] += 1000.0
        torch.manual_seed(0)
        with torch.no_grad():
            return float(policy.forward(pre(batch))[0])

    assert loss(mask=True, poison=True) == pytest.approx(loss(mask=True, poison=False), rel=1e-6)
    assert loss(mask=False, poison=True) > 10 * loss(mask=False, poison=False)


def train(tool: str, merged: DatasetRef, out: Path, *extra: str) -> Path:
    p = subprocess.run([str(BIN / tool), f"--config_path={TINY}", f"--dataset.repo_id={merged.repo_id}",
                        f"--dataset.root={merged.path}", f"--output_dir={out}", *extra], env=ENV,
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, f"{tool} rc={p.returncode}\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
    return out / "checkpoints" / "last" / "pretrained_model"


def act_once(ckpt: Path, merged: DatasetRef) -> torch.Tensor:
    policy = get_policy_class("diffusion").from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    frame = merged.load()[0]
    obs = {k: v.unsqueeze(0) for k, v in frame.items() if k in policy.config.input_features}
    with torch.no_grad():
        return post(policy.select_action(pre(obs)))


@pytest.mark.slow
def test_plain_lerobot_train_on_a_merged_dataset(merged, tmp_path):
    ckpt = train("lerobot-train", merged, tmp_path / "plain")
    assert act_once(ckpt, merged).shape == (1, 2)


@pytest.mark.slow
def test_rtot_train_masks_balances_and_picks_a_camera(merged, tmp_path):
    ckpt = train("rtot-train", merged, tmp_path / "rtot", "--takeover_share=0.5", f"--camera={CAM.split('.')[-1]}")
    policy = get_policy_class("diffusion").from_pretrained(ckpt)
    visual = [k for k, f in policy.config.input_features.items() if f.type is FeatureType.VISUAL]
    assert visual == [CAM] and policy.config.do_mask_loss_for_padding
    assert act_once(ckpt, merged).shape == (1, 2)
    bad = subprocess.run([str(BIN / "rtot-train"), f"--config_path={TINY}", f"--dataset.repo_id={merged.repo_id}",
                          f"--dataset.root={merged.path}", f"--output_dir={tmp_path / 'bad'}", "--camera=wrist"],
                         env=ENV, capture_output=True, text=True)
    assert bad.returncode != 0 and "the dataset has ['cam']" in bad.stderr


@pytest.mark.parametrize("dagger", [None, 4], ids=["lerobot-record", "dagger"])
def test_datasets_recorded_by_lerobot_as_they_are(tmp_path, dagger):
    """No RTOT columns: a plain demonstration masks nothing; a DAgger dataset masks the policy's frames."""
    ref = make(tmp_path / "ds", 5, [10, 12], rtot=False, dagger=dagger, action_names=ACTIONS)
    base = LeRobotDataset(ref.repo_id, root=ref.path, delta_timestamps={"action": [i / 10 for i in range(8)]})
    view = TakeoverTrainingData(base, list(range(8)))
    item = view[2]  # a chunk of frames 2..9 of episode 0
    expected = np.zeros(8, bool) if dagger is None else np.arange(2, 10) < dagger
    np.testing.assert_array_equal(item["action_is_pad"].numpy(), expected)


@pytest.mark.slow
def test_rtot_train_trains_on_a_plain_lerobot_record_dataset(tmp_path):
    ref = make(tmp_path / "ds", 5, [10, 12], rtot=False, action_names=ACTIONS)
    ckpt = train("rtot-train", ref, tmp_path / "train")
    assert act_once(ckpt, ref).shape == (1, 2)


def test_normalization_statistics_of_the_initial_demonstrations_alone(merged):
    """--normalization_stats=initial: the policy is scaled to the initial episodes' ranges, not the union's."""
    ds = merged.load()
    initial = LeRobotDataset("local/initial", root=merged.path.parent / "initial").meta.stats
    view = TakeoverTrainingData(ds, None, stats_from="initial")
    for key in ("action", "observation.state"):
        varied = initial[key]["max"] != initial[key]["min"]  # the state's dataset tag is constant in `initial`
        for stat in ("min", "max", "mean", "std"):
            got, union = view.meta.stats[key][stat], ds.meta.stats[key][stat]
            np.testing.assert_allclose(got[varied], initial[key][stat][varied], rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(got[~varied], union[~varied], rtol=1e-6, atol=1e-6)
        assert not np.allclose(ds.meta.stats[key]["max"], initial[key]["max"])  # the takeovers reach further
    assert TakeoverTrainingData(ds, None).meta is ds.meta and view.meta.stats is not ds.meta.stats
    # a dimension the demonstrations held constant keeps the union's range: 1 / eps would scale it otherwise
    const = where_constant(  # a zero range, float jitter about a constant, a range that varied
        {"a": {"min": np.array([0.0, 0.12, 1.0]), "max": np.array([0.0, 0.12 + 1e-9, 2.0]), "count": np.array([5])}},
        {"a": {"min": np.array([-0.2, 0.1198, 0.0]), "max": np.array([0.3, 0.12, 3.0]), "count": np.array([9])}})
    np.testing.assert_array_equal(const["a"]["min"], [-0.2, 0.1198, 1.0])
    np.testing.assert_array_equal(const["a"]["max"], [0.3, 0.12, 2.0])
    assert const["a"]["count"].tolist() == [5]
    with pytest.raises(ValueError, match="choose one of"):
        TakeoverTrainingData(ds, None, stats_from="takeovers")


def test_takeover_share_draws_that_share(merged):
    ds = merged.load()
    view = TakeoverTrainingData(ds, None, takeover_share=0.5, seed=1)
    episodes = np.array([int(view[k]["episode_index"]) for k in range(len(view))])
    assert 0.35 < np.isin(episodes, [3, 4]).mean() < 0.65  # 20 of 56 frames are takeovers: natural share 0.36
    with pytest.raises(ValueError, match="both takeover and initial"):
        TakeoverTrainingData(LeRobotDataset("local/d2", root=merged.path.parent / "takeovers"), None,
                             takeover_share=0.5)
