"""One RTOT round: deploy a policy, collect N takeovers, merge them into its training data, retrain.

Each step's result lands in the round's folder and is recorded in `lineage.json` only once complete, so a
round run again after an interruption skips finished steps, goes on with a stopped collection from its saved
takeovers (`recording/resume.py`), and with one that ran out of rollouts short of its takeovers once more rollouts
are allowed, and redoes a half-trained policy from its start. The new policy's folder
gets a copy of the lineage, so a checkpoint says which policy and data it came from.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..datasets import DatasetRef, merge
from ..ledger import Ledger
from ..recording.record import RtotRecordConfig, rtot_record
from .presets import train_policy

logger = logging.getLogger(__name__)
LINEAGE = "lineage.json"


@dataclass
class RoundConfig(RtotRecordConfig):
    base_repo_id: str = ""  # the policy's training data so far (D_I, or the previous round's merge)
    base_root: str | None = None  # its folder (default: $HF_LEROBOT_HOME/<base_repo_id>)
    merged_repo_id: str = ""  # default: <base_repo_id>_it_<round_name>
    train_config: str = "tiny"  # a preset (tiny, cpu, gpu: configs/train/) or an rtot-train config file
    train_args: list[str] = field(default_factory=list)  # more rtot-train flags, e.g. ['--camera=ee_cam']
    train: bool = True  # false: collect and merge only (train the merged dataset yourself, e.g. other flags)
    output_dir: Path = Path("outputs/rounds/a")  # takeovers/, dataset/, train/, lineage.json

    def __post_init__(self) -> None:
        self.takeover = True
        if not self.base_repo_id:
            raise ValueError("pass --base_repo_id (and --base_root): the dataset the policy was trained on")
        self.base.info()  # a missing or damaged base names itself now, not after the takeovers are collected
        super().__post_init__()
        if not self.round_name:
            raise ValueError("pass --round_name (a, b, ...): it names the new policy, π_IT^<round_name>")
        if self.num_takeovers <= 0:
            raise ValueError("pass --num_takeovers=N: how many takeover demonstrations this round collects")

    @property
    def base(self) -> DatasetRef:
        return DatasetRef(self.base_repo_id, Path(self.base_root) if self.base_root else None)


class Round:
    """The folder of one round and what is done in it (its lineage: the inputs, then each finished step)."""

    def __init__(self, out: Path, inputs: dict[str, Any]) -> None:
        self.out = Path(out)
        self.ledger = Ledger(self.out / LINEAGE, within="done", inputs=inputs)
        self.lineage = self.ledger.doc
        if self.lineage["inputs"] != inputs:
            raise ValueError(f"{self.out} holds a round with other inputs ({self.lineage['inputs']}); "
                             "pass another --output_dir, or remove it to start over")

    def done(self, step: str) -> bool:
        if step in self.ledger.steps:
            logger.info("round %s: %s already done, skipped", self.lineage["inputs"]["round"], step)
            return True
        return False

    def finish(self, step: str, started: float, /, **result: Any) -> None:
        self.ledger.finish(step, started, **result)


def run_round(cfg: RoundConfig) -> dict[str, Any]:
    """Run (or go on with) the round `cfg` describes; returns the lineage."""
    out, base = Path(cfg.output_dir), cfg.base
    training = {"train_config": cfg.train_config, "train_args": list(cfg.train_args)} if cfg.train else {"train": False}
    inputs = {"round": cfg.round_name, "policy": str(cfg.policy.pretrained_path), "dataset": base.repo_id,
              "dataset_root": str(base.path), "takeovers": cfg.num_takeovers, **training}
    rnd = Round(out, inputs)
    takeovers = DatasetRef(cfg.dataset.repo_id, out / "takeovers")
    merged = DatasetRef(cfg.merged_repo_id or f"{base.repo_id}_it_{cfg.round_name}", out / "dataset")
    train_dir = out / "train"

    short = rnd.ledger.steps.get("collect")
    if short and short["episodes"] < cfg.num_takeovers and short["rollouts"] < cfg.dataset.num_episodes:
        logger.info("round %s: %d of %d takeovers in %d rollouts; more rollouts are allowed now (%d): the collection "
                    "goes on", cfg.round_name, short["episodes"], cfg.num_takeovers, short["rollouts"],
                    cfg.dataset.num_episodes)
        rnd.ledger.forget("collect", "merge", "train")
    if not rnd.done("collect"):  # a collection that was stopped goes on from its saved takeovers
        t0 = time.perf_counter()
        rec = rtot_record(replace(cfg, resume=takeovers.path.exists(),
                                  dataset=replace(cfg.dataset, root=str(takeovers.path))))
        if rec.episodes == 0:
            raise RuntimeError(f"no takeover in {cfg.dataset.num_episodes} rollouts: nothing to merge; allow more "
                               "rollouts (--dataset.num_episodes) or check the operator")
        rnd.finish("collect", t0, repo_id=takeovers.repo_id, root=takeovers.path, episodes=rec.episodes,
                   frames=rec.frames, rollouts=rec.rollouts, discarded=rec.discarded, policy_s=rec.policy_s)
    if not rnd.done("merge"):
        t0 = time.perf_counter()
        merge([base, takeovers], merged, overwrite=True)
        rnd.finish("merge", t0, repo_id=merged.repo_id, root=merged.path,
                   episodes=merged.info().total_episodes)
    if cfg.train and not rnd.done("train"):
        t0 = time.perf_counter()
        logger.info("round %s: training π_IT^%s", cfg.round_name, cfg.round_name)
        policy = train_policy(merged, train_dir, cfg.train_config, f"--job_name=pi_IT_{cfg.round_name}",
                              *cfg.train_args)
        rnd.finish("train", t0, name=f"pi_IT^{cfg.round_name}", policy=policy)
        (policy / "rtot_lineage.json").write_text(json.dumps(rnd.lineage, indent=2, default=str))
    return rnd.lineage
