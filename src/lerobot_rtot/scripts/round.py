"""One takeover round: deploy --policy.path, collect --num_takeovers takeovers, merge, retrain (π_IT^<round>).

    rtot-round --round_name=a --policy.path=outputs/pi_I_20/checkpoints/last/pretrained_model \
        --base_repo_id=local/pen_demos_20 --base_root=data/pen_demos_20 --num_takeovers=20 \
        --robot.type=rtot_sim --robot.id=sim --teleop.type=rtot_sim_operator --teleop.robot_id=sim \
        --dataset.repo_id=local/pen_takeovers_a --dataset.num_episodes=200 --dataset.fps=10 \
        --dataset.episode_time_s=20 --dataset.single_task="Put the pen into the box." \
        --train_config=cpu --train_args='[--camera=ee_cam]' --output_dir=outputs/rounds/a
    # round b: the policy and data round a made
    rtot-round --round_name=b --policy.path=outputs/rounds/a/train/checkpoints/last/pretrained_model \
        --base_repo_id=local/pen_demos_20_it_a --base_root=outputs/rounds/a/dataset ... --output_dir=outputs/rounds/b

Every `rtot-record --takeover=true` flag applies to the collection (`--dataset.num_episodes` caps the rollouts);
run it again after an interruption and it goes on from the first unfinished step.
"""

import logging

from lerobot.configs import parser

from ..training.rounds import RoundConfig, run_round
from .entry import run_cli

logger = logging.getLogger(__name__)


@parser.wrap()
def rtot_round_cli(cfg: RoundConfig) -> None:
    lineage = run_round(cfg)
    logger.info("round %s done: %s", cfg.round_name, lineage["done"])


def main() -> None:
    run_cli(rtot_round_cli, plugins=True)


if __name__ == "__main__":
    main()
