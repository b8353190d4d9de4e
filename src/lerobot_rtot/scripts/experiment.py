"""The paper's experiment (section IV) in simulation, one command: D_I by the scripted expert, π_I on its
subsets, two takeover rounds with the simulated operator, every policy on the same fixed trials, Algorithm 1,
and a Markdown report with the paper's tables and figures.

    rtot-experiment --config_path=configs/experiment/smoke.yaml          # minutes: the plumbing end to end
    rtot-experiment --config_path=configs/experiment/cpu.yaml --task=pen_in_box --camera=ee_cam
    rtot-experiment --config_path=configs/experiment/cpu.yaml --context=imitate   # ablation: context actions
    rtot-experiment --config_path=configs/experiment/state.yaml --task=rice_scoop  # the state lane: no cameras
    rtot-experiment --config_path=configs/experiment/state.yaml --seeds='[1, 2, 3]'  # each policy once per seed
    rtot-experiment --config_path=configs/experiment/state.yaml --seeds='[1, 2, 3]' --report_only=true  # pool the
        # seeds' reports (seed_<s>/report/results.json, run here or elsewhere) without running anything
    rtot-experiment --config_path=configs/experiment/state.yaml --task=rice_scoop --scale_check=true  # π_I^60 alone,
        # in seed_1000/ where the run with --seeds='[1000, 1001]' takes it as done

Every stage is cached in <output_dir>/stages.json: run it again and it goes on where it stopped; a stage whose
inputs changed (a flag, the preset, an earlier stage) is redone with everything after it.
"""

import logging
import time

from lerobot.configs import parser

from ..experiment import ExperimentConfig, Report, SeedsReport, run_protocol, run_scale_check, seed_results
from .entry import run_cli

logger = logging.getLogger(__name__)


@parser.wrap()
def experiment_cli(cfg: ExperimentConfig) -> None:
    t0 = time.perf_counter()
    if cfg.scale_check:
        for seed in cfg.seeds:
            r = run_scale_check(cfg.for_seed(seed, own_folder=True))
            logger.info("seed %d: %s scores %.3g on the paper's %d trials and %.3g on the extended %d (means; "
                        "the expert's demos %.3g: %.0f %% and %.0f %% of it)", seed, r["policy"], r["paper"]["mean"],
                        r["paper"]["n"], r["extended"]["mean"], r["extended"]["n"], r["expert_score"],
                        100 * r["paper"]["of_expert"], 100 * r["extended"]["of_expert"])
        logger.info("this run: %.0f s", time.perf_counter() - t0)
        return
    for seed in [] if cfg.report_only else cfg.seeds:
        parts = run_protocol(cfg.for_seed(seed))
        path = Report(*parts).write()
        stages = parts[0].stages
        spent = "\n".join(f"  {name:<28} {s:>8.0f} s{'' if name in stages.ran else ' (cached)'}"
                          for name, s in stages.seconds().items())
        logger.info("seed %d, time per stage:\n%s", seed, spent)
    if len(cfg.seeds) > 1:
        path = SeedsReport(cfg, seed_results(cfg)).write()
    logger.info("this run: %.0f s. The report: %s", time.perf_counter() - t0, path)


def main() -> None:
    run_cli(experiment_cli, plugins=True, configs="experiment")


if __name__ == "__main__":
    main()
