"""Every place the plugin reaches past LeRobot 0.6.1's public API, in one module.

Raising the pinned LeRobot means reading this file and running `tests/test_lerobot_internals.py`, which checks
each hook against the installed LeRobot. Each import is inside its function: the foundations layer loads no
LeRobot module by itself.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any
from unittest import mock


def global_conditioning(policy: Any, batch: dict[str, Any]) -> Any:
    """The vector a diffusion policy's denoiser is conditioned on (`DiffusionModel._prepare_global_conditioning`):
    (B, D) from a preprocessed batch with an observation history (B, n_obs_steps, ...)."""
    return denoiser(policy)._prepare_global_conditioning(batch)


def denoiser(policy: Any) -> Any:
    """The model behind a diffusion policy (`DiffusionPolicy.diffusion`): its `unet`, `noise_scheduler`, `config`
    and `conditional_sample`, which the policy's own failure scores run."""
    return policy.diffusion


def watch_plans(policy: Any, seen: Callable[[Any, Any], None]) -> None:
    """From now on every chunk `policy` samples is handed to `seen(global_cond, chunk)` as well: (B, D) and
    (B, horizon, action_dim), normalized (the denoiser's `conditional_sample`, wrapped on this instance, which
    `generate_actions` calls where the policy plans)."""
    model = denoiser(policy)
    sample = model.conditional_sample

    def sampled(batch_size: int, global_cond: Any = None, **kw: Any) -> Any:
        chunk = sample(batch_size, global_cond=global_cond, **kw)
        seen(global_cond, chunk)
        return chunk

    model.conditional_sample = sampled


def mid_block_features(policy: Any, noisy: Any, timestep: Any, global_cond: Any) -> Any:
    """(B, channels, steps): what the denoiser's U-Net computes at its narrowest, after its mid modules
    (`DiffusionConditionalUnet1d.mid_modules`), for `noisy` chunks (B, horizon, action_dim) at `timestep` (B,)
    under `global_cond` (B, D); read by a forward hook on the last mid module during one U-Net call."""
    unet, seen = denoiser(policy).unet, []
    handle = unet.mid_modules[-1].register_forward_hook(lambda _m, _args, out: seen.append(out))
    try:
        unet(noisy, timestep, global_cond=global_cond)
    finally:
        handle.remove()
    return seen[-1]


def observation_queues(policy: Any) -> dict[str, Any]:
    """A diffusion policy's observation history, filled by `select_action` (`DiffusionPolicy._queues`)."""
    return policy._queues


def frame_bytes(frame: dict[str, Any]) -> int:
    """What one recorded frame holds in memory, as LeRobot's rollout ring buffer counts it."""
    from lerobot.rollout.ring_buffer import _estimate_frame_bytes

    return _estimate_frame_bytes(frame)


def run_training(cfg: Any) -> None:
    """LeRobot's training loop on a parsed config: `lerobot_train.train` without its CLI wrapper, which would
    parse the command line again."""
    import lerobot.scripts.lerobot_train as lerobot_train

    lerobot_train.train.__wrapped__(cfg)


@contextlib.contextmanager
def training_datasets(wrap: Callable[[Any, Any, Any], tuple[Any, Any]]) -> Iterator[None]:
    """While it lasts, LeRobot's trainer gets its datasets through `wrap(train_cfg, train, evaluation)`, which
    returns the pair it trains and evaluates on (`lerobot_train.make_train_eval_datasets`)."""
    import lerobot.scripts.lerobot_train as lerobot_train

    make = lerobot_train.make_train_eval_datasets

    def wrapped(train_cfg: Any) -> tuple[Any, Any]:
        return wrap(train_cfg, *make(train_cfg))

    with mock.patch.object(lerobot_train, "make_train_eval_datasets", wrapped):
        yield


@contextlib.contextmanager
def episodes_loaded_by(load: Callable[[Any], Any]) -> Iterator[None]:
    """While it lasts, a dataset's metadata reads its episodes' rows with `load(root)`
    (`dataset_metadata.load_episodes`, which a resume calls)."""
    from lerobot.datasets import dataset_metadata

    with mock.patch.object(dataset_metadata, "load_episodes", load):
        yield
