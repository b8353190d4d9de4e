"""Subset, merge, push to a local hub, summarize or repair LeRobotDatasets, in the style of `lerobot-edit-dataset`.

    rtot-dataset --repo_id=local/demos --root=data/demos --operation.type=subset --operation.first=20 \
        --new_repo_id=local/demos_20 --new_root=data/demos_20
    rtot-dataset --operation.type=merge --operation.repo_ids='[local/demos_20, local/takeovers_a]' \
        --operation.roots='[data/demos_20, data/takeovers_a]' --new_repo_id=local/d_it_a --new_root=data/d_it_a
    rtot-dataset --repo_id=local/d_it_a --root=data/d_it_a --operation.type=push --operation.hub=hub
    rtot-dataset --repo_id=local/d_it_a --root=data/d_it_a --operation.type=info
    rtot-dataset --repo_id=local/takeovers_a --root=data/takeovers_a --operation.type=repair  # after a killed writer
"""

import logging
from dataclasses import dataclass
from pathlib import Path

import draccus
from lerobot.configs import parser

from ..datasets import DatasetRef, dataset_info, merge, push_local, subset
from ..datasets.info import format_info
from ..datasets.spool import restore
from .entry import run_cli

logger = logging.getLogger(__name__)


@dataclass
class OperationConfig(draccus.ChoiceRegistry):
    pass


@OperationConfig.register_subclass("subset")
@dataclass
class SubsetOperation(OperationConfig):
    first: int | None = None  # the first N episodes
    episodes: list[int] | None = None  # or these episodes


@OperationConfig.register_subclass("merge")
@dataclass
class MergeOperation(OperationConfig):
    repo_ids: list[str] | None = None  # the sources, in order
    roots: list[str] | None = None  # their folders (default: $HF_LEROBOT_HOME/<repo_id>)


@OperationConfig.register_subclass("push")
@dataclass
class PushOperation(OperationConfig):
    hub: str = "hub"  # the local hub folder; the dataset goes to <hub>/<new_repo_id or repo_id>


@OperationConfig.register_subclass("info")
@dataclass
class InfoOperation(OperationConfig):
    pass


@OperationConfig.register_subclass("repair")
@dataclass
class RepairOperation(OperationConfig):
    """After a killed `rtot-record` writer: back to its last durable episode (what came after it is removed),
    then the episodes it had been handed and spooled are saved after it."""


@dataclass
class RtotDatasetConfig:
    operation: OperationConfig
    repo_id: str | None = None  # the source (subset, push, info, repair)
    root: str | None = None  # its folder (default: $HF_LEROBOT_HOME/<repo_id>)
    new_repo_id: str | None = None  # the destination (subset, merge; push: the name on the hub)
    new_root: str | None = None  # its folder (default: $HF_LEROBOT_HOME/<new_repo_id>)
    overwrite: bool = False  # replace an existing destination


def _ref(repo_id: str | None, root: str | None, flag: str) -> DatasetRef:
    if not repo_id:
        raise ValueError(f"pass --{flag} (and --{flag.replace('repo_id', 'root')} for a dataset outside "
                         "$HF_LEROBOT_HOME)")
    return DatasetRef(repo_id, Path(root) if root else None)


def run(cfg: RtotDatasetConfig) -> DatasetRef | str:
    op = cfg.operation
    if isinstance(op, MergeOperation):
        if not op.repo_ids or (op.roots is not None and len(op.roots) != len(op.repo_ids)):
            raise ValueError("pass --operation.repo_ids='[a, b, ...]' and, if given, as many --operation.roots")
        roots = op.roots or [None] * len(op.repo_ids)
        return merge([DatasetRef(r, Path(p) if p else None) for r, p in zip(op.repo_ids, roots, strict=True)],
                     _ref(cfg.new_repo_id, cfg.new_root, "new_repo_id"), overwrite=cfg.overwrite)
    src = _ref(cfg.repo_id, cfg.root, "repo_id")
    if isinstance(op, SubsetOperation):
        return subset(src, _ref(cfg.new_repo_id, cfg.new_root, "new_repo_id"), op.first, op.episodes,
                      overwrite=cfg.overwrite)
    if isinstance(op, PushOperation):
        return push_local(src, op.hub, cfg.new_repo_id, overwrite=cfg.overwrite)
    if isinstance(op, RepairOperation):
        removed, saved = restore(src.repo_id, src.path)
        return (f"{src.path} repaired ({len(removed)} files removed, {len(saved)} spooled episodes saved): "
                f"{src.load().num_episodes} episodes")
    return format_info(dataset_info(src))


@parser.wrap()
def rtot_dataset(cfg: RtotDatasetConfig) -> None:
    out = run(cfg)
    logger.info("%s", out if isinstance(out, str) else f"{out.repo_id} is at {out.path}")


def main() -> None:
    run_cli(rtot_dataset)


if __name__ == "__main__":
    main()
