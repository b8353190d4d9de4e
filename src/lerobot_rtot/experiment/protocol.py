"""The paper's protocol (section IV) in simulation, as cached stages:

collect D_I^N by the scripted expert → D_I^n as its first n → π_I^n for every size → round a: π_I^<first> with
the simulated operator until `takeovers` takeovers are saved, merged into D_I^<first>, π_IT^a trained on the
union → round b from π_IT^a and D_IT^a → every policy on the same fixed trials (paper + extended) → Algorithm 1
on those rollouts. Every dataset lands in the local hub folder; `report.py` turns the stages into the report.
"""

from __future__ import annotations

import logging
import shutil
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from lerobot.configs.dataset import DatasetRecordConfig

from ..atomic import write_json, write_text
from ..datasets import DatasetRef, push_local, subset
from ..ood.analysis import HELD_OUT, ModelSpec, RolloutSpec, learned_risk, run_algorithm1, save_detector
from ..ood.learned_risk import LearnedRiskDetector
from ..policy.checkpoint import policy_config
from ..policy.embeddings import PolicyEmbedder
from ..recording.demos import record_expert_demos, record_policy_rollouts
from ..robots.rtot_sim import RtotSimConfig
from ..shipped import config_file
from ..sim.catalog import task_facts
from ..sim.tasks import TASKS
from ..training.presets import train_policy, with_env_normalization
from ..training.rounds import RoundConfig, run_round
from .config import ExperimentConfig
from .stages import Stages, away_from

logger = logging.getLogger(__name__)
SPLITS = ("paper", "extended")
ROUND_TRIALS = 10_000  # round r draws its rollouts from train trials r·10 000 on: none of D_I's configurations
RISK_TRIALS = ROUND_TRIALS // 2  # and a learned risk for its driver from r·10 000 + 5 000 on: none of the round's


Evals = dict[tuple[str, str], dict[str, Any]]  # evaluation stage results by (policy name, split)


@dataclass
class TrainedPolicy:
    name: str  # pi_I_20, pi_IT_a: folder and stage names
    label: str  # π_I^20, π_IT^a: tables
    demos: int  # demonstrations it was trained on (initial + takeover)
    dataset: DatasetRef
    path: Path  # its pretrained_model
    key: str  # the training stage's fingerprint


def dataset_ref(d: dict[str, Any]) -> DatasetRef:
    return DatasetRef(d["repo_id"], Path(d["root"]))


def _as_dict(ref: DatasetRef) -> dict[str, str]:
    return {"repo_id": ref.repo_id, "root": str(ref.path)}


class Protocol:
    def __init__(self, cfg: ExperimentConfig) -> None:
        self.cfg = cfg
        self.stages = Stages(cfg.output_dir, cfg.reuse)
        preset = config_file(cfg.train_config, "train")
        mode = cfg.env_state_norm.get(cfg.task) if cfg.env_state else None
        own = mode and with_env_normalization(preset, mode)
        self.train_text = own or preset.read_text()
        self._own_config = cfg.output_dir / f"{preset.stem}_env_{mode.lower()}.yaml" if own else None
        self._preset = preset

    def robot(self, id: str, **kw: Any) -> RtotSimConfig:
        return RtotSimConfig(id=id, camera_names=self.cfg.cameras, **self.cfg.sim_options(), **kw)

    def hub_ref(self, name: str) -> DatasetRef:
        repo_id = f"{self.cfg.repo_prefix}_{name}"
        return DatasetRef(repo_id, self.cfg.hub / repo_id)

    def train_args(self, name: str, rounds: int = 1) -> list[str]:
        """`rounds`: how many rounds' takeovers the data holds. π_I's holds none (0), so it trains under the default
        --context=mask whatever the run's: the same flags, the same stage, one an ablation of the context reuses."""
        c = self.cfg
        steps = [f"--steps={c.train_steps}", f"--save_freq={c.train_steps}"] if c.train_steps else []
        camera = [] if c.state_only else [f"--camera={c.camera}"]
        context = c.context if rounds else "mask"
        share = [f"--takeover_share={s}"] if rounds and (s := c.share_for(rounds)) is not None else []
        extra = [*share, *c.round_train_args] if rounds else []
        return [f"--job_name={name}", f"--seed={c.seed}", f"--context={context}", *steps, *camera, *c.train_args,
                *extra]

    @property
    def train_file(self) -> Path:
        """The train config the policies train on: the preset, or the run's own (written here when first needed)."""
        own = self._own_config
        if own is None:
            return self._preset
        if not own.is_file() or own.read_text() != self.train_text:
            write_text(own, self.train_text)
        return own

    def train_inputs(self, name: str, data_key: str, rounds: int = 1) -> dict[str, Any]:
        return {"data": data_key, "config": self.train_text, "args": self.train_args(name, rounds)}

    # stages ---------------------------------------------------------------------------------------------------

    def collect(self) -> dict[str, Any]:
        c = self.cfg
        ref = self.hub_ref(f"D_I_{c.demos}")

        def run(resume: bool) -> dict[str, Any]:
            shutil.rmtree(ref.path, ignore_errors=True)
            eps = record_expert_demos(self.robot("collect"), ref.repo_id, ref.path, c.demos)
            return {**_as_dict(ref), "episodes": len(eps), "frames": sum(e.frames for e in eps),
                    "expert_score": sum(e.score for e in eps) / len(eps)}

        return self.stages.run("collect", self.collect_inputs(), run)

    def collect_inputs(self) -> dict[str, Any]:
        """What D_I depends on. The task's revision only from 1 on: runs from before revisions keep their cache."""
        c = self.cfg
        revision = TASKS[c.task].revision
        return {"task": c.task, "embodiment": c.embodiment, "cameras": c.cameras, "image_size": c.image_size,
                "demos": c.demos, "state": c.state, "env_state": c.env_state,
                **({"task_revision": revision} if revision else {})}

    def round_inputs(self, driver_key: str, data_key: str, first_trial: int, trials: list[int] | None = None,
                     detector: str | None = None) -> dict[str, Any]:
        """What a takeover round's collection and merge depend on (its training is a stage of its own). The
        expert's recovery revision only from 1 on, as the task's; every setting of the operator, given or default;
        the trials it plays where they are not all (`trials`), the detector that asks for takeovers where one does
        (its stage's key); the sampling noise keyed per trial (since rounds repeat their driver's rollouts alone:
        rounds keyed per rollout before are not reused). Not the rollouts allowed (`--takeover_rollouts`): a
        collection stops at its takeovers, and one that ran out of rollouts goes on from them when more are
        allowed (`run_round`)."""
        c, recovery = self.cfg, TASKS[self.cfg.task].recovery_revision
        return {"data": data_key, "driver": driver_key, "takeovers": c.takeovers,
                "context_s": c.context_s, "first_trial": first_trial, "noise_seed": c.seed, "noise_per": "trial",
                "operator": c.operator_effective, **({"recovery_revision": recovery} if recovery else {}),
                **({"trials": trials} if trials is not None else {}),
                **({"detector": detector} if detector is not None else {}),
                **away_from({"overtime_s": c.takeover_overtime_s, "keep_unfinished": c.keep_unfinished_takeovers},
                            {"overtime_s": 0.0, "keep_unfinished": True})}

    def round_detector(self, r: str, driver: TrainedPolicy, robot: RtotSimConfig) -> dict[str, Any]:
        """The detector that asks round `r`'s operator to take over (one stage), its folder under
        rounds/detector_<r>/: fitted for its driver on the driver's training data, or (learned_risk) on the driver's
        rollouts alone on trials of the rounds' split that neither this round (`robot`'s) nor the evaluations play:
        learned on the round's own trials, replayed with the same noise until the first press, it would know their
        outcomes."""
        c, out = self.cfg, self.cfg.output_dir / "rounds" / f"detector_{r}"
        spec = ModelSpec(driver.name, str(driver.path), driver.dataset.repo_id, str(driver.dataset.path))
        inputs = {"policy": driver.key, "detector": c.round_detector, "alpha": c.ood_alpha, "ridge": c.ood_ridge,
                  "held_out": HELD_OUT, **away_from({"calibration": c.round_detector_calibration},
                                                    {"calibration": "held_out"})}
        if c.round_detector != LearnedRiskDetector.kind:
            return self.stages.run(f"detector_{r}", inputs, lambda resume: {"path": str(save_detector(
                spec, c.round_detector, out, c.ood_alpha, c.ood_ridge, c.round_detector_calibration))})
        alone = self.driver_alone(f"risk_{r}", driver, replace(robot, first_trial=robot.first_trial + RISK_TRIALS,
                                                                trials=None), c.risk_rollouts)
        rollouts = RolloutSpec(alone["repo_id"], alone["root"], f"risk_{r}", driver.name)

        def fit(resume: bool) -> dict[str, Any]:
            try:
                det, _ = learned_risk(spec, PolicyEmbedder.load(driver.path), [rollouts], c.ood_alpha)
            except ValueError as err:
                raise RuntimeError(f"round {r}: no learned risk for {driver.label} from its {c.risk_rollouts} "
                                   f"rollouts alone ({err}); raise --risk_rollouts") from err
            return {"path": str(det.save(out))}

        return self.stages.run(f"detector_{r}", {**inputs, "rollouts": alone["key"]}, fit)

    def driver_alone(self, name: str, driver: TrainedPolicy, robot: RtotSimConfig, n: int) -> dict[str, Any]:
        """`driver` alone on `robot`'s first `n` trials, batched as the run's evaluations are (one stage)."""
        c = self.cfg
        return self.stages.run(name, {"policy": driver.key, "first_trial": robot.first_trial, "n": n,
                                      "noise_seed": c.seed, "batch": c.eval_batch_size},
                               lambda resume: record_evaluation(driver.path, replace(robot, id=name),
                                                                self.hub_ref(name), n, c.eval_batch_size,
                                                                c.eval_device, c.seed))

    def failing_trials(self, r: str, driver: TrainedPolicy, robot: RtotSimConfig) -> list[int]:
        """The trials of round `r`'s candidates its driver fails alone (one stage: an evaluation of the driver on
        them, batched as the run's evaluations are). A rollout is the driver alone until the first press only at
        batch size 1 (`--eval_batch_size=1`, about 8× slower); batched, each candidate met other noise, so a
        failing trial is one the driver fails with some draws of it."""
        c = self.cfg
        alone = self.driver_alone(f"alone_{r}", driver, robot, c.takeover_rollouts)
        failing = [robot.first_trial + i for i, ok in enumerate(alone["successes"]) if not ok]
        logger.info("round %s: %s fails %d of %d trials alone; the round plays those", r, driver.label,
                    len(failing), c.takeover_rollouts)
        if not failing:
            raise RuntimeError(f"round {r}: {driver.label} fails none of its {c.takeover_rollouts} candidate trials "
                               "alone; raise --takeover_rollouts, or run the round with --round_trials=all")
        return failing

    def initial_data(self, full: dict[str, Any]) -> dict[int, dict[str, Any]]:
        out = {self.cfg.demos: full}
        for n in self.cfg.subsets:
            ref = self.hub_ref(f"D_I_{n}")
            out[n] = self.stages.run(f"subset_{n}", {"data": full["key"], "first": n}, lambda resume, n=n, ref=ref: {
                **_as_dict(subset(dataset_ref(full), ref, first=n, overwrite=True)), "episodes": n})
        return out

    def train(self, name: str, label: str, demos: int, data: dict[str, Any], rounds: int = 0,
              init: TrainedPolicy | None = None) -> TrainedPolicy:
        """`rounds`: `data` holds that many rounds' takeovers (π_IT: the run's context mode and round flags apply);
        `init`: start from that policy's weights (LeRobot's fine-tuning, `--policy.path`), not from scratch."""
        out, side_by_side = self.cfg.output_dir / "train" / name, self.cfg.train_workers > 1
        args = [*self.train_args(name, rounds), *([f"--policy.path={init.path}"] if init else [])]
        inputs = {**self.train_inputs(name, data["key"], rounds), **({"init": init.key} if init else {})}
        result = self.stages.run(f"train_{name}", inputs, lambda resume: {"policy": str(train_policy(
            dataset_ref(data), out, self.train_file, *args, threads=1 if side_by_side else None,
            log=out.with_name(f"{name}.log") if side_by_side else None))})
        return TrainedPolicy(name, label, demos, dataset_ref(data), Path(result["policy"]), result["key"])

    def takeover_round(self, index: int, r: str, driver: TrainedPolicy,
                       base: dict[str, Any]) -> tuple[TrainedPolicy, dict]:
        """Deploy `driver` with the simulated operator, merge its takeovers into `base` (one stage), train π_IT^r on
        the union (another: a variant that changes only the training reuses the round's takeovers)."""
        c, name = self.cfg, f"pi_IT_{r}"
        out = c.output_dir / "rounds" / r
        robot = self.robot(f"round_{r}", first_trial=ROUND_TRIALS * (index + 1))
        trials = self.failing_trials(r, driver, robot) if c.round_trials == "failing" else None
        robot = replace(robot, trials=trials)
        rollouts = len(trials) if trials is not None else c.takeover_rollouts
        detector = self.round_detector(r, driver, robot) if c.round_detector is not None else None

        def run(resume: bool) -> dict[str, Any]:
            if not resume:  # a round left by other inputs: start it over (run_round resumes its own steps)
                shutil.rmtree(out, ignore_errors=True)
            policy = policy_config(driver.path)
            lineage = run_round(RoundConfig(
                robot=robot, teleop=replace(c.operator_config, robot_id=robot.id), policy=policy, round_name=r,
                play_sounds=False, num_takeovers=c.takeovers, context_s=c.context_s, base_repo_id=base["repo_id"],
                base_root=base["root"], merged_repo_id=self.hub_ref(f"D_IT_{r}").repo_id, train=False,
                noise_seed=c.seed, output_dir=out, takeover_overtime_s=c.takeover_overtime_s,
                keep_unfinished_takeovers=c.keep_unfinished_takeovers,
                ood_detector=Path(detector["path"]) if detector else None, ood_request_takeover=detector is not None,
                dataset=DatasetRecordConfig(repo_id=self.hub_ref(f"D_T_{r}").repo_id, fps=robot.fps,
                                            num_episodes=rollouts,
                                            single_task=task_facts(c.task).instruction,
                                            episode_time_s=TASKS[c.task].episode_s, push_to_hub=False)))
            done = lineage["done"]
            if (got := done["collect"]["episodes"]) < c.takeovers:
                if trials is None or not got:
                    raise RuntimeError(f"round {r}: {got} takeovers in {rollouts} rollouts, {c.takeovers} asked for; "
                                       "raise --takeover_rollouts (the round goes on from the takeovers it has)")
                logger.warning("round %s: %d takeovers in the %d trials %s fails alone, %d asked for: π_IT^%s trains "
                               "on those", r, got, rollouts, driver.label, c.takeovers, r)
            takeovers = push_local(dataset_ref(done["collect"]), c.hub, overwrite=True)
            merged = push_local(dataset_ref(done["merge"]), c.hub, overwrite=True)
            collected = {**{k: done["collect"][k] for k in ("episodes", "rollouts", "discarded")},
                         "policy_s": done["collect"].get("policy_s")}  # a collect from before it was counted: None
            return {"takeovers": _as_dict(takeovers), **_as_dict(merged), "lineage": str(out / "lineage.json"),
                    "collected": collected}

        result = self.stages.run(f"round_{r}", self.round_inputs(driver.key, base["key"], robot.first_trial, trials,
                                                                 detector and detector["key"]), run)
        init = driver if c.round_init == "driver" else None
        taken = c.takeovers if trials is None else result["collected"]["episodes"]  # failing trials: what they gave
        return self.train(name, f"π_IT^{r}", driver.demos + taken, result, rounds=index + 1, init=init), result

    def eval_jobs(self, policies: list[TrainedPolicy]) -> list[tuple[TrainedPolicy, str, int]]:
        """Each policy on the paper's trials and on the extended ones: (policy, split, trials)."""
        sizes = (self.cfg.eval_paper, self.cfg.eval_extended)
        return [(p, split, n) for p in policies for split, n in zip(SPLITS, sizes, strict=True)]

    def evaluate(self, jobs: list[tuple[TrainedPolicy, str, int]]) -> Evals:
        """Each (policy, split, n): the policy on the split's first n trials, `eval_workers` stages at a time."""
        c = self.cfg
        stages = [(f"eval_{p.name}_{split}", {"policy": p.key, "split": split, "n": n, "noise_seed": c.seed,
                                               "batch": c.eval_batch_size},
                   partial(record_evaluation, p.path, self.robot(f"eval_{p.name}", trial_split=split, first_trial=0),
                           self.hub_ref(f"eval_{p.name}_{split}"), n, c.eval_batch_size, c.eval_device, c.seed))
                  for p, split, n in jobs]
        results = self.stages.run_all(stages, c.eval_workers)
        return {(p.name, split): r for (p, split, _), r in zip(jobs, results, strict=True)}

    def ood(self, policies: list[TrainedPolicy], evals: dict[tuple[str, str], dict[str, Any]]) -> dict[str, Any]:
        c = self.cfg
        out = c.output_dir / "ood"
        models = [ModelSpec(p.name, str(p.path), p.dataset.repo_id, str(p.dataset.path)) for p in policies]

        def run(resume: bool) -> dict[str, Any]:
            shutil.rmtree(out, ignore_errors=True)
            run_algorithm1(models, eval_rollouts(policies, evals, "paper"), out, c.estimators, c.ood_alpha,
                           c.ood_ridge, own_rollouts=eval_rollouts(policies, evals, "extended"), trial_plots=1,
                           policy_scores=c.policy_scores)
            return {"dir": str(out)}

        inputs = {"policies": [p.key for p in policies], "evals": sorted(e["key"] for e in evals.values()),
                  "estimators": c.estimators, "alpha": c.ood_alpha, "ridge": c.ood_ridge, "held_out": HELD_OUT}
        if c.policy_scores:  # a run without them keeps the key it had before they existed
            inputs["policy_scores"] = c.policy_scores
        return self.stages.run("ood", inputs, run)


def record_evaluation(policy: Path, robot: RtotSimConfig, ref: DatasetRef, n: int, batch_size: int,
                      device: str, noise_seed: int) -> dict[str, Any]:
    """One evaluation stage: every frame recorded, the score per trial (module level: it runs in a worker). The
    sampling noise is seeded per trial and tick, the same for every policy of the run (common random numbers)."""
    shutil.rmtree(ref.path, ignore_errors=True)
    eps = record_policy_rollouts(policy, robot, ref.repo_id, ref.path, n, batch_size=batch_size, device=device,
                                 noise_seed=noise_seed)
    return {**_as_dict(ref), "seeds": [e.config["seed"] for e in eps], "scores": [e.score for e in eps],
            "successes": [e.success for e in eps], "frames": [e.frames for e in eps]}


def eval_rollouts(policies: list[TrainedPolicy], evals: Evals, split: str) -> list[RolloutSpec]:
    """Each policy's evaluation rollouts on `split`, named for Algorithm 1 and tied to the policy that drove them."""
    return [RolloutSpec(evals[p.name, split]["repo_id"], evals[p.name, split]["root"], f"{p.name}_{split}", p.name)
            for p in policies]


def run_scale_check(cfg: ExperimentConfig) -> dict[str, Any]:
    """The preset's check: π_I^<demos> alone on the paper's and the extended trials, its mean score beside the
    expert's (the state lane's rule: 50–90 % of trials, rice ≥ 50 % of the expert's grams). Its stages are the
    protocol's own, so the whole protocol run later takes them as done. Writes `scale_check.json`."""
    proto = Protocol(cfg)
    full = proto.collect()
    policy = proto.train(f"pi_I_{cfg.demos}", f"π_I^{cfg.demos}", cfg.demos, full)
    result: dict[str, Any] = {"policy": policy.label, "expert_score": full["expert_score"]}
    jobs = proto.eval_jobs([policy])
    evals = proto.evaluate(jobs)
    for _, split, n in jobs:
        mean = sum(evals[policy.name, split]["scores"]) / n
        result[split] = {"mean": mean, "of_expert": mean / full["expert_score"], "n": n}
    write_json(cfg.output_dir / "scale_check.json", {**result, "stage_seconds": proto.stages.seconds()}, indent=2)
    return result


def run_protocol(cfg: ExperimentConfig) -> tuple[Protocol, list[TrainedPolicy], dict[tuple[str, str], dict[str, Any]],
                                                  dict[str, Any]]:
    """Every stage, in order (finished ones skipped); returns the policies in the paper's table order, their
    evaluations by (policy, split), and the OOD stage."""
    proto = Protocol(cfg)
    full = proto.collect()
    initial = proto.initial_data(full)
    pool = ThreadPoolExecutor(cfg.train_workers)  # each training is a process of its own
    try:
        # the policy round a deploys first: its round collects beside the other trainings
        trained = {n: pool.submit(proto.train, f"pi_I_{n}", f"π_I^{n}", n, initial[n])
                   for n in sorted(initial, key=lambda n: (n != cfg.round_start, n))}
        if cfg.train_workers == 1:
            wait(trained.values())
        rounds, base, driver = [], initial[cfg.round_start], trained[cfg.round_start].result()
        for i, r in enumerate(cfg.rounds):  # each round deploys the last policy and adds to its training data
            driver, base = proto.takeover_round(i, r, driver, base)
            rounds.append(driver)
        pis = [trained[n].result() for n in sorted(initial)]
    finally:  # a failure or Ctrl-C starts no training still waiting
        pool.shutdown(cancel_futures=True)
    policies = sorted(pis + rounds, key=lambda p: (p.demos, p.name.startswith("pi_IT")))
    evals = proto.evaluate(proto.eval_jobs(policies))
    ood = proto.ood(policies, evals)
    return proto, policies, evals, ood
