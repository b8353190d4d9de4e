"""What one run of the paper's experiment is: a task, a camera, the data sizes, the training preset, the trials."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from lerobot.configs.types import NormalizationMode
from lerobot.teleoperators.config import TeleoperatorConfig

from ..choices import check_choice, check_choices
from ..ood.estimators import ESTIMATORS
from ..ood.policy_scores import CALIBRATIONS
from ..ood.policy_scores import SCORES as POLICY_SCORES
from ..sim.catalog import TASK_FACTS
from ..sim.features import CAMERAS
from ..sim.options import ObservationOptions, WorldOptions
from ..teleoperators.sim_operator import SimOperatorConfig
from ..training import CONTEXT_MODES
from .stages import away_from

ROUND_INITS = ("scratch", "driver")
ROUND_TRIAL_CHOICES = ("all", "failing")
SHARE_PER = ("union", "round")


def operator_settings() -> list[str]:
    """What `--operator` may set: the simulated operator's own fields, not a teleop's id or the robot it watches."""
    base = {f.name for f in fields(TeleoperatorConfig)} | {"robot_id"}
    return sorted(f.name for f in fields(SimOperatorConfig) if f.name not in base)


@dataclass
class ExperimentConfig(WorldOptions, ObservationOptions):
    """The task, embodiment, image size and state layout are the simulated robot's (`WorldOptions`,
    `ObservationOptions`)."""

    name: str = "custom"  # the preset (smoke, cpu, gpu): names the output folder and the datasets
    camera: str = "ee_cam"  # the one camera the policies see (the paper: EE or scene, one per policy)
    state_only: bool = False  # no camera at all: the state lane (with env_state, the policies see the objects)
    image_size: int = 64
    demos: int = 60  # D_I^60, by the scripted expert
    subsets: list[int] = field(default_factory=lambda: [20, 40])  # D_I^20, D_I^40: the first N of D_I^60
    rounds: list[str] = field(default_factory=lambda: ["a", "b"])  # π_IT^a from π_I^<round_from>, then b; []: π_I only
    # the π_I^N round a deploys (0: the first of --subsets); e.g. --subsets='[10, 20, 30, 40]' --round_from=20
    # puts π_I^10 and π_I^30 on the curve of score against the seconds the expert drove, beside the rounds
    round_from: int = 0
    takeovers: int = 20  # takeover demonstrations per round
    takeover_rollouts: int = 200  # at most this many rollouts per round to collect them
    # which of those trials a round plays: all, or only the ones its driver fails alone (failing: a stage evaluates
    # the driver alone on them first; the round keeps what those trials give, up to --takeovers): an operator who
    # takes over only where the policy would fail
    round_trials: str = "all"
    context_s: float = 3.0  # seconds before each takeover kept with it
    # rtot-record's: a takeover under way at the trial's time limit goes on this long for the operator to finish it
    # (0: the limit cuts it), and whether a takeover the limit cut while the operator drove is kept
    takeover_overtime_s: float = 0.0
    keep_unfinished_takeovers: bool = True
    context: str = "mask"  # mask: train on the operator's actions only; imitate: the ablation, context actions too
    train_config: str = "cpu"  # a preset under configs/train/ (tiny, cpu, gpu) or an rtot-train config file
    train_steps: int = 0  # 0: the preset's steps
    train_args: list[str] = field(default_factory=list)  # more rtot-train flags, e.g. ['--batch_size=16']
    # rtot-train flags for the π_IT policies only, e.g. ['--normalization_stats=initial']: a variant of the rounds'
    # training that reuses (--reuse) a run's π_I, their evaluations and its rounds' takeovers
    round_train_args: list[str] = field(default_factory=list)
    # the share of π_IT's samples drawn from takeover episodes (rtot-train --takeover_share; null: as recorded):
    # the finishing operator's long takeovers, drawn as often as their frames, crowd out the demonstrations
    # (docs/results/takeover_diagnosis/)
    takeover_share: float | None = 0.25
    # how that share meets later rounds: union (one share for all the union's takeovers, whatever their count) or
    # round (each round's takeovers take the share of the draw and the data before keep their proportions, so
    # π_IT^r draws 1 - (1 - share)^r from takeovers: π_IT^a 0.25, π_IT^b 0.4375)
    takeover_share_per: str = "union"
    round_init: str = "scratch"  # π_IT^r from a fresh initialization, or from its round's driver's weights (driver)
    # a detector that asks the rounds' operator to take over (rtot-record --ood_request_takeover): an estimator
    # (mcd, oas, ...) or a policy score (denoising_loss, chunk_spread, plan_loss, unet_mid), fitted for each
    # round's driver on its training data, or learned_risk, fitted on the driver's rollouts alone on
    # --risk_rollouts trials of the rounds' split that neither the round nor the evaluations play (null: nobody
    # asks). With --operator='{own_judgement: false}' its requests are the only takeovers;
    # {own_judgement: false, random_requests_per_s: R} with no detector is the control at random
    round_detector: str | None = None
    risk_rollouts: int = 50
    # the frames a policy score that asks is calibrated on: the held-out training episodes' (held_out), or the
    # frames where the policy plans in every training episode (plans), where it is taken live
    round_detector_calibration: str = "held_out"
    # the simulated operator's settings in the rounds (--teleop.* of rtot_sim_operator), e.g. {settle_s: 2.0}
    operator: dict[str, Any] = field(default_factory=dict)
    # per task, how the environment state is normalized where the preset's choice does not suit it, e.g.
    # {trousers_fold: IDENTITY}: the run trains on the preset with that ENV mapping, written into its folder
    env_state_norm: dict[str, str] = field(default_factory=dict)
    eval_paper: int = 10  # the paper's trials
    eval_extended: int = 50  # the extended list, for intervals
    eval_batch_size: int = 10  # evaluation robots in lockstep on one policy call per tick
    eval_workers: int = 1  # evaluation stages side by side, a process each (each runs on one core)
    # π_I trainings side by side, one torch thread each, the rounds starting beside them once their driver is
    # trained; 1: one after another, each on rtot-train's own threads, then the rounds
    train_workers: int = 1
    eval_device: str = "cpu"  # where evaluation runs the policy (cuda with the gpu preset); the sim is on the CPU
    estimators: list[str] = field(default_factory=lambda: ["mcd", "oas"])  # the first draws the figures
    # the policy's own failure scores beside them (denoising_loss, chunk_spread), on its own rollouts where it
    # plans; each costs a few plans of the policy per scored frame
    policy_scores: list[str] = field(default_factory=list)
    ood_alpha: float = 0.05  # the detectors' calibrated false-alarm rate on held-out training frames
    ood_ridge: float = 1e-3  # MCD's regularized path where a policy's data has fewer frames than dimensions
    bootstrap: int = 2000  # resamples for the bootstrap intervals (0.95 coverage)
    seed: int = 1000  # training seed (initialization, data order) of a one-seed run; the bootstrap's seed
    seeds: list[int] = field(default_factory=list)  # every policy once per seed, each under seed_<s>/ (default [seed])
    output_dir: Path | None = None  # default: outputs/experiment/<name>/<task>_<camera>[_context_imitate]
    scale_check: bool = False  # only π_I^<demos> and its trials, beside the expert: the check that picks a preset
    report_only: bool = False  # run nothing: the report over --seeds from each seed's report/results.json
    reuse: Path | None = None  # a run's output_dir whose finished stages with the same inputs are taken, not redone
    # (default for --context=imitate: the masked run's folder, so the ablation shares its π_I and their trials)
    hub: Path = Path("outputs/hub")  # the local hub folder every dataset lands in
    repo_prefix: str = ""  # default: local/rtot_<name>_<task>_<camera>

    def __post_init__(self) -> None:
        self.check_sim_options("--")
        if not self.state_only:
            check_choice("--camera", self.camera, CAMERAS, hint=" (or --state_only=true)")
        if sorted(self.subsets) != self.subsets or not self.subsets or self.subsets[-1] >= self.demos:
            raise ValueError(f"--subsets={self.subsets} must be increasing and below --demos={self.demos}")
        if self.round_from and self.round_from not in self.subsets:
            raise ValueError(f"--round_from={self.round_from}: round a deploys a π_I^N of --subsets={self.subsets}; "
                             "name one of them (or 0: the first)")
        if self.context not in CONTEXT_MODES:
            raise ValueError(f"--context={self.context!r}: mask (the operator's actions only) or imitate (the "
                             "context frames' too)")
        check_choices("--estimators", self.estimators, ESTIMATORS, at_least_one=True)
        check_choices("--policy_scores", self.policy_scores, POLICY_SCORES)
        if self.risk_rollouts < 4:
            raise ValueError(f"--risk_rollouts={self.risk_rollouts}: a learned risk is judged out of fold on at "
                             "least 2 failed and 2 successful trials; give it at least 4 rollouts (default 50)")
        if self.round_detector is not None:
            check_choice("--round_detector", self.round_detector, [*ESTIMATORS, *POLICY_SCORES])
        check_choice("--round_detector_calibration", self.round_detector_calibration, CALIBRATIONS)
        if min(self.eval_paper, self.eval_extended, self.eval_workers, self.train_workers, self.takeovers) < 1:
            raise ValueError("--eval_paper, --eval_extended, --eval_workers, --train_workers and --takeovers must "
                             "each be at least 1")
        modes = [m.value for m in NormalizationMode]
        if bad := {t: m for t, m in self.env_state_norm.items() if t not in TASK_FACTS or m not in modes}:
            raise ValueError(f"--env_state_norm={bad}: name tasks of {sorted(TASK_FACTS)} and modes of {modes}")
        if self.takeover_share is not None and not 0 < self.takeover_share < 1:
            raise ValueError(f"--takeover_share={self.takeover_share}: a share in (0, 1), or null (as recorded)")
        if self.takeover_overtime_s < 0:
            raise ValueError(f"--takeover_overtime_s={self.takeover_overtime_s} must be >= 0 seconds (0: none)")
        check_choice("--round_init", self.round_init, ROUND_INITS)
        check_choice("--takeover_share_per", self.takeover_share_per, SHARE_PER)
        check_choice("--round_trials", self.round_trials, ROUND_TRIAL_CHOICES)
        check_choices("--operator (the simulated operator's settings)", self.operator, operator_settings())
        operator = SimOperatorConfig(**self.operator)  # its own checks (seconds >= 0), before anything runs
        if not operator.own_judgement and self.round_detector is None and not operator.random_requests_per_s:
            raise ValueError("--operator={own_judgement: false} takes over only when asked, and nothing asks: pass "
                             "--round_detector (e.g. plan_loss), or random_requests_per_s in --operator, or "
                             "own_judgement: true")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"--seeds={self.seeds} repeats a seed")
        self.seeds = self.seeds or [self.seed]
        if self.report_only and (len(self.seeds) < 2 or self.scale_check):
            raise ValueError(f"--report_only=true pools two or more --seeds' reports (got --seeds={self.seeds}"
                             f"{' and --scale_check=true' if self.scale_check else ''}): name the seeds to pool")
        run = f"{self.task}_{self.view}"
        ablation = "" if self.context == "mask" else f"_context_{self.context}"  # never the masked run's folder
        self.output_dir = self.output_dir or Path("outputs/experiment") / self.name / f"{run}{ablation}"
        self.reuse = self.reuse or (Path("outputs/experiment") / self.name / run if ablation else None)
        self.repo_prefix = self.repo_prefix or f"local/rtot_{self.name}_{run}{ablation}"

    def for_seed(self, seed: int, own_folder: bool = False) -> ExperimentConfig:
        """One seed's protocol: this run itself if it has one seed (unless `own_folder`: the scale check, whose
        stages a run over several seeds finds there), else a run in its own folder and datasets."""
        if self.seeds == [seed] and not own_folder:
            return self
        return replace(self, seed=seed, seeds=[seed], report_only=False, output_dir=self.output_dir / f"seed_{seed}",
                       reuse=self.reuse and self.reuse / f"seed_{seed}", repo_prefix=f"{self.repo_prefix}_s{seed}")

    @property
    def operator_config(self) -> SimOperatorConfig:
        """The simulated operator of the rounds: its defaults, with --operator's settings over them."""
        return SimOperatorConfig(**self.operator)

    @property
    def operator_effective(self) -> dict[str, Any]:
        """Every setting the rounds' operator acts on, given or default: what their takeovers are keyed on, so a
        changed default collects them again instead of reusing rounds that another operator ran. A patience left
        to the task is keyed as the task's seconds (rounds from before tasks had their own keep their cache)."""
        from ..sim.tasks import TASKS  # the scenes load only where a run is keyed, not where a config is parsed

        op = self.operator_config
        values = {name: getattr(op, name) for name in operator_settings()}
        values["patience_s"] = op.patience_for(TASKS[self.task])
        return away_from(values, op.NEUTRAL)

    def share_for(self, rounds: int) -> float | None:
        """The share of takeover samples for a policy trained on `rounds` rounds' takeovers (None: as recorded)."""
        if self.takeover_share is None or self.takeover_share_per == "union":
            return self.takeover_share
        return round(1 - (1 - self.takeover_share) ** rounds, 6)

    @property
    def round_start(self) -> int:
        """N of the π_I^N round a deploys."""
        return self.round_from or self.subsets[0]

    @property
    def round_drivers(self) -> dict[str, str]:
        """Each round's π_IT by name, with the policy its round deployed: π_I^<round_start>, then the round
        before's π_IT."""
        names = [f"pi_I_{self.round_start}", *(f"pi_IT_{r}" for r in self.rounds)]
        return dict(zip(names[1:], names[:-1], strict=True))

    @property
    def view(self) -> str:
        return "state" if self.state_only else self.camera

    @property
    def cameras(self) -> list[str]:
        return [] if self.state_only else [self.camera]
