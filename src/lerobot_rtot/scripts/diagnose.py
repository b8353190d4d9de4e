"""Why takeovers help or hurt: one round's controlled variants against the default, on the same trials and seeds.

    rtot-diagnose --config_path=configs/diagnosis/pen_in_box.yaml                 # every variant, both seeds
    rtot-diagnose --config_path=configs/diagnosis/pen_in_box.yaml --only='[stats_initial]'   # one (and default)
    rtot-diagnose --config_path=configs/diagnosis/pen_in_box.yaml --report_only=true   # the table, nothing run

Each variant is an rtot-experiment run (its command and log in <output_dir>/logs/) reusing the default run's
stages; the table lands in <output_dir>/report/ (table.md, results.json with every trial's score), or in
--report_dir: the same runs tabled for another round (--round=a) beside the config's.
"""

import logging
import time

from lerobot.configs import parser

from ..experiment.diagnosis import Diagnosis, DiagnosisConfig, run_variants
from .entry import run_cli

logger = logging.getLogger(__name__)


@parser.wrap()
def diagnose_cli(cfg: DiagnosisConfig) -> None:
    t0 = time.perf_counter()
    if not cfg.report_only:
        run_variants(cfg)
    path = Diagnosis(cfg).write()
    logger.info("%.0f s. The table: %s\n%s", time.perf_counter() - t0, path, path.read_text())


def main() -> None:
    run_cli(diagnose_cli, configs="diagnosis")


if __name__ == "__main__":
    main()
