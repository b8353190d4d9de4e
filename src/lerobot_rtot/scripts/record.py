"""Record demonstrations by teleoperation, or, with `--takeover=true`, takeover demonstrations on a policy.

    # initial demos: only ticks with the trigger held are recorded
    rtot-record --robot.type=rtot_sim --robot.id=sim --teleop.type=rtot_sim_expert --teleop.robot_id=sim \
        --dataset.repo_id=local/pen_demos --dataset.root=data/pen_demos --dataset.num_episodes=20
    # takeovers: the policy drives, the operator takes over; context + correction = one episode
    rtot-record --takeover=true --policy.path=outputs/train/pi_I/checkpoints/last/pretrained_model \
        --robot.type=rtot_sim --robot.id=sim --teleop.type=rtot_sim_operator --teleop.robot_id=sim \
        --dataset.repo_id=local/pen_takeovers --dataset.root=data/pen_takeovers --dataset.num_episodes=10
"""

import logging

from lerobot.configs import parser

from ..recording.record import RtotRecordConfig, push_to_hub, rtot_record
from .entry import run_cli

logger = logging.getLogger(__name__)


@parser.wrap()
def rtot_record_cli(cfg: RtotRecordConfig) -> None:
    rec = rtot_record(cfg)
    if not rec.episodes:
        logger.warning("no %s saved in %d %s: nothing was written", "takeover" if cfg.takeover else "episode",
                       cfg.dataset.num_episodes, "rollouts" if cfg.takeover else "episodes")
        return
    logger.info("recorded %d episodes (%d frames) into %s", rec.episodes, rec.frames, rec.root)
    if cfg.dataset.push_to_hub:
        push_to_hub(rec, cfg.dataset)


def main() -> None:
    run_cli(rtot_record_cli, plugins=True)


if __name__ == "__main__":
    main()
