"""Why takeovers help or hurt: controlled variants of one round, each changing one thing against the default.

Every variant is an `rtot-experiment` run of the same lane, seed and rounds with its own flags; all but the
default reuse the default run's stages (`--reuse`), so a variant redoes only what its flags change: a training
flag only the π_IT it reaches and their evaluations, an operator setting the round's takeovers too, an extra
subset only that π_I. The table scores one round's π_IT (`--round`) against every π_I of the default run.
Evaluations are seeded per trial (common random numbers), so every policy of a seed meets the same noise
on the same trial and a paired difference is paired in the noise too. The table pools seeds and resamples
seeds, then trials, as the report over seeds does.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.datasets import LeRobotDataset

from ..atomic import write_json, write_text
from ..choices import check_choices
from ..ledger import Ledger
from ..sim.catalog import task_facts
from .grasps import undone_grasps
from .label_consistency import label_consistency
from .pen_grasps import takeover_openings
from .protocol import SPLITS
from .report import bootstrap_ci

logger = logging.getLogger(__name__)
DEFAULT = "default"
# how a round's takeovers begin, per task that has a reading: counts by kind, with "takeovers" the total
OPENINGS = {"pen_in_box": takeover_openings, "trousers_fold": undone_grasps}


@dataclass
class Variant:
    flags: list[str] = field(default_factory=list)  # rtot-experiment flags beside the shared ones
    policy: str = ""  # the policy the row scores (default: the round's π_IT; pi_I_<n>: more demonstrations)
    tests: str = ""  # the hypothesis, for the table


@dataclass
class DiagnosisConfig:
    experiment: str = "state"  # the experiment preset (configs/experiment/) or file every variant starts from
    task: str = "pen_in_box"
    seeds: list[int] = field(default_factory=lambda: [1000, 1001])
    round: str = "a"  # the round whose π_IT the rows score and whose takeovers they count
    flags: list[str] = field(default_factory=list)  # rtot-experiment flags every variant shares
    variants: dict[str, Variant] = field(default_factory=lambda: {DEFAULT: Variant()})
    only: list[str] = field(default_factory=list)  # run these variants (and the default they reuse); [] = all
    workers: int = 2  # runs side by side, each trains with one torch thread (2 cores: two runs at once)
    output_dir: Path = Path("outputs/diagnosis/pen_in_box")  # seed_<s>/<variant>/, logs/, report/
    # where the table goes (default: <output_dir>/report): one per round of the same runs (--round=a beside b)
    report_dir: Path | None = None
    report_only: bool = False  # run nothing: the table from the runs already there
    bootstrap: int = 2000  # resamples for the intervals (seeds, then trials)

    def __post_init__(self) -> None:
        if DEFAULT not in self.variants:
            raise ValueError(f"--variants needs a {DEFAULT!r} variant: the others reuse its stages")
        check_choices("--only", self.only, self.variants)
        if not self.seeds or self.workers < 1:
            raise ValueError("--seeds needs a seed and --workers at least 1")

    @property
    def policy(self) -> str:
        """The round's π_IT: what a row scores unless its variant names another policy."""
        return f"pi_IT_{self.round}"

    def policy_of(self, variant: str) -> str:
        return self.variants[variant].policy or self.policy

    def run_dir(self, variant: str, seed: int) -> Path:
        return self.output_dir / f"seed_{seed}" / variant

    def command(self, variant: str, seed: int) -> list[str]:
        """The variant's run as a user types it."""
        name = "" if variant == DEFAULT else f"_{variant}"
        reuse = [] if variant == DEFAULT else [f"--reuse={self.run_dir(DEFAULT, seed)}"]
        return [str(Path(sys.executable).parent / "rtot-experiment"), f"--config_path={self.experiment}",
                f"--task={self.task}", f"--seed={seed}", *self.flags, *self.variants[variant].flags,
                "--eval_workers=1", "--train_workers=1", f"--output_dir={self.run_dir(variant, seed)}",
                f"--repo_prefix=local/diag_{self.output_dir.name}_s{seed}{name}", *reuse]


def run_variants(cfg: DiagnosisConfig) -> None:
    """The default of every seed first (the others reuse it), then the rest, `workers` at a time."""
    names = cfg.only or list(cfg.variants)
    waves = [[(DEFAULT, s) for s in cfg.seeds], [(v, s) for v in names if v != DEFAULT for s in cfg.seeds]]
    env = {**os.environ, **({"OMP_NUM_THREADS": "1"} if cfg.workers > 1 else {})}
    logs = cfg.output_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)

    def run(job: tuple[str, int]) -> None:
        variant, seed = job
        log = logs / f"{variant}_s{seed}.log"
        logger.info("%s, seed %d: running (log: %s)", variant, seed, log)
        with log.open("w") as out:
            done = subprocess.run(cfg.command(variant, seed), env=env, stdout=out, stderr=subprocess.STDOUT)
        if done.returncode != 0:
            raise RuntimeError(f"{variant}, seed {seed} failed (exit {done.returncode}); its log: {log}")
        logger.info("%s, seed %d: done", variant, seed)

    with ThreadPoolExecutor(cfg.workers) as pool:
        for wave in waves:
            list(pool.map(run, wave))


def label(policy: str) -> str:
    """pi_I_20 -> π_I^20, pi_IT_a -> π_IT^a: the paper's name of a run's policy."""
    kind, _, n = policy.removeprefix("pi_").partition("_")
    return f"π_{kind}^{n}"


def scores(results: dict[str, Any], policy: str) -> np.ndarray:
    """A policy's score on every trial of the run, the paper's then the extended ones."""
    trials = results["trials"][policy]
    return np.concatenate([np.asarray(trials[split]["scores"], float) for split in SPLITS])


class Diagnosis:
    def __init__(self, cfg: DiagnosisConfig) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seeds[0])
        done = {v: [s for s in cfg.seeds if self._scored(v, s)] for v in cfg.variants}
        if not done[DEFAULT]:
            raise FileNotFoundError(f"no default run is there ({cfg.run_dir(DEFAULT, cfg.seeds[0])}, ...): run the "
                                    "diagnosis without --report_only first")
        if fewer := [f"{v} (seed {', '.join(map(str, have)) or 'none'})" for v, have in done.items()
                     if have != cfg.seeds]:
            logger.warning("run on fewer seeds, each tabled over its own (none: not in the table): %s",
                           "; ".join(fewer))
        # a variant on fewer seeds (a way first tried on one seed) is paired with the default on those; a default
        # that stopped before its round (it collected too few takeovers) leaves its seed to the variants' own π_I
        self.names = [v for v, have in done.items() if have]
        self.runs = {v: {s: self._load(v, s) for s in done[v]} for v in self.names}
        self.seeds = [s for s in cfg.seeds if any(s in runs for runs in self.runs.values())]
        trials = self.runs[DEFAULT][done[DEFAULT][0]]["trials"]
        self.initial = sorted((p for p in trials if p.startswith("pi_I_")), key=lambda p: int(p.removeprefix("pi_I_")))

    def _scored(self, variant: str, seed: int) -> bool:
        """Whether the run's report scores the row's policy (a run stopped before that round has a report too)."""
        report = self._report(variant, seed)
        return report.is_file() and self.cfg.policy_of(variant) in json.loads(report.read_text())["trials"]

    def _report(self, variant: str, seed: int) -> Path:
        return self.cfg.run_dir(variant, seed) / "report" / "results.json"

    def _load(self, variant: str, seed: int) -> dict[str, Any]:
        run = self.cfg.run_dir(variant, seed)
        results = json.loads(self._report(variant, seed).read_text())
        results["stages"] = Ledger(run / "stages.json").steps
        return results

    def labels(self, seed: int) -> dict[str, Any]:
        """The default run's takeover labels (its round's) against D_I^<first subset>, beside the demonstrations
        beyond it (`initial`, `demos`: their counts)."""
        stages = self.runs[DEFAULT][seed]["stages"]
        first = int(next(k for k in stages if k.startswith("subset_")).removeprefix("subset_"))

        def load(d: dict[str, Any], **kw: Any) -> LeRobotDataset:
            return LeRobotDataset(d["repo_id"], root=d["root"], **kw)

        full = load(stages["collect"])
        new = load(stages["collect"], episodes=list(range(first, full.meta.total_episodes)))
        labels = label_consistency(load(stages[f"subset_{first}"]), load(stages[self.round_stage]["takeovers"]), new)
        return {**labels, "initial": first, "demos": full.meta.total_episodes}

    @property
    def round_stage(self) -> str:
        return f"round_{self.cfg.round}"

    def grid(self, variant: str, policy: str, seeds: list[int]) -> np.ndarray:
        """(seeds, trials) scores of `policy` in `variant`'s runs of `seeds`."""
        return np.stack([scores(self.runs[variant][s], policy) for s in seeds])

    def initial_grid(self, policy: str) -> np.ndarray:
        """(seeds, trials) scores of a π_I over every seed, from the default's run or, where it stopped, a variant's
        (they share the π_I and its evaluations)."""
        return np.stack([scores(self.runs[DEFAULT].get(s) or next(runs[s] for runs in self.runs.values() if s in runs),
                                policy) for s in self.seeds])

    def row(self, name: str) -> dict[str, Any]:
        v, runs, policy = self.cfg.variants[name], self.runs[name], self.cfg.policy_of(name)
        seeds = list(runs)
        mine = self.grid(name, policy, seeds)
        row: dict[str, Any] = {"variant": name, "tests": v.tests, "flags": v.flags, "policy": policy,
                               "seeds": seeds, "mean": float(mine.mean()), "per_seed": mine.mean(axis=1).tolist(),
                               "scores": mine.tolist()}
        paired = [s for s in seeds if s in self.runs[DEFAULT]]  # the seeds whose default scored its round
        against = {**{p: (name, p, seeds) for p in self.initial}, "default": (DEFAULT, self.cfg.policy, paired)}
        for ref, (variant, theirs, over) in against.items():
            if not over:
                row[f"minus_{ref}"] = None
                continue
            d = mine[[seeds.index(s) for s in over]] - self.grid(variant, theirs, over)
            row[f"minus_{ref}"] = {"diff": float(d.mean()), "ci": bootstrap_ci(d, self.cfg.bootstrap, self.rng),
                                   "seeds": over}
        if policy.startswith("pi_IT"):
            row["operator_s"] = [r["operator_seconds"][f"D_T^{self.cfg.round}"] for r in runs.values()]
            collected = [r["stages"].get(self.round_stage, {}).get("collected", {}) for r in runs.values()]
            row["kept"] = [c.get("episodes") for c in collected]
            row["discarded"] = [c.get("discarded") for c in collected]
            row["rollouts"] = [c.get("rollouts") for c in collected]
            # presses (kept or not) per second the policy drove: the rate a control at random is matched to
            row["presses_per_s"] = [(c["episodes"] + c["discarded"]) / c["policy_s"] if c.get("policy_s") else None
                                    for c in collected]
            if (openings := self.openings(runs.values())) is not None:
                row["openings"] = openings
        return row

    def openings(self, runs: Any) -> list[dict[str, int]] | None:
        """How each run's round takeovers begin, where the task has a reading and the takeovers hold what it reads
        (the state lane's environment state)."""
        takeovers = [r["stages"].get(self.round_stage, {}).get("takeovers") for r in runs]
        if (read := OPENINGS.get(self.cfg.task)) is None or None in takeovers:
            return None
        try:
            return [read(LeRobotDataset(t["repo_id"], root=t["root"])) for t in takeovers]
        except ValueError as e:
            logger.info("how the takeovers begin is not tabled: %s", e)
            return None

    def results(self) -> dict[str, Any]:
        first = next(iter(self.runs[DEFAULT].values()))["trials"][self.initial[0]]
        grids = {p: self.initial_grid(p) for p in self.initial}
        return {"task": self.cfg.task, "seeds": self.seeds, "round": self.cfg.round,
                "pi_I": {p: {"per_seed": g.mean(axis=1).tolist(), "scores": g.tolist()} for p, g in grids.items()},
                "trial_seeds": {split: first[split]["seeds"] for split in SPLITS},
                "rows": [self.row(n) for n in self.names],
                "label_consistency": {s: self.labels(s) for s in self.runs[DEFAULT]}}

    def write(self) -> Path:
        out = self.cfg.report_dir or self.cfg.output_dir / "report"
        res = self.results()
        write_json(out / "results.json", res, indent=2)
        unit = task_facts(self.cfg.task).score
        fmt = unit.fmt
        n = len(res["rows"][0]["scores"][0])

        def ci(d: dict[str, Any] | None, seeds: list[int]) -> str:
            if d is None:
                return "—"
            only = f" (seed {', '.join(map(str, d['seeds']))})" if d["seeds"] != seeds else ""
            return (f"{unit.number(d['diff'], signed=True)} "
                    f"[{', '.join(unit.number(x, signed=True) for x in d['ci'])}]{only}")

        def each(xs: list, f: str = "{}") -> str:
            return " / ".join("—" if x is None else f.format(x) for x in xs)

        minus = " | ".join(f"− {label(p)}" for p in self.initial)
        pis = ", ".join(f"{label(p)} {each([fmt(m) for m in v['per_seed']])}"
                        for p, v in res["pi_I"].items())
        lines = [f"# Takeover diagnosis: {self.cfg.task}, seeds {', '.join(map(str, self.seeds))}", "",
                 f"Each row one training (per seed) evaluated on the same {n} trials (the paper's and the extended "
                 f"ones) with the same seeded noise; differences paired over trials, 95 % intervals resampling seeds, "
                 f"then trials, in {unit.difference}. Per seed: {pis}.", "",
                 f"| variant | tests | policy | score (per seed) | {minus} | − default {label(self.cfg.policy)} "
                 f"| operator s | kept / discarded presses | presses per policy minute | rollouts |",
                 "|---|---|---|---|" + "---|" * (len(self.initial) + 5)]
        for r in res["rows"]:
            op = (each(r["operator_s"], "{:.0f}"), " · ".join(f"{each([k])} / {each([d])}" for k, d in zip(
                  r["kept"], r["discarded"], strict=True)), each([p and 60 * p for p in r["presses_per_s"]], "{:.1f}"),
                  each(r["rollouts"])) if "operator_s" in r else ("—",) * 4
            only = f", seed {', '.join(map(str, r['seeds']))} only" if r["seeds"] != self.seeds else ""
            lines.append(f"| {r['variant']} | {r['tests']} | {r['policy']} | {fmt(r['mean'])} "
                         f"({each([fmt(m) for m in r['per_seed']])}{only}) | "
                         f"{' | '.join(ci(r[f'minus_{p}'], r['seeds']) for p in [*self.initial, 'default'])} | "
                         f"{' | '.join(op)} |")
        labelled = list(res["label_consistency"])
        counts = res["label_consistency"][labelled[0]]
        first, demos = f"D_I^{counts['initial']}", f"D_I^{counts['demos']}"
        lines += ["", f"Label consistency (the default round): each frame matched to its nearest {first} frame in the "
                  "policy's scaled view; medians of the state and action gaps, and the action gap at states as near "
                  "as new demonstrations' median (per seed).", "",
                  "| frames of | state gap | action gap | action gap at near states (share near) | actions outside "
                  f"{first}'s range |", "|---|---|---|---|---|"]
        for kind, what in (("new_demos", f"new demonstrations ({demos} beyond {first})"),
                            ("takeovers", f"takeovers' operator frames (D_T^{self.cfg.round})")):
            rows = [res["label_consistency"][s][kind] for s in labelled]
            lines.append(f"| {what} | {each([r['state_gap'] for r in rows], '{:.3f}')} | "
                         f"{each([r['action_gap'] for r in rows], '{:.3f}')} | "
                         f"{each([r['action_gap_near'] for r in rows], '{:.3f}')} "
                         f"({each([100 * r['near_share'] for r in rows], '{:.0f} %')}) | "
                         f"{each([100 * r['actions_outside_range'] for r in rows], '{:.1f} %')} |")
        reopened = [res["label_consistency"][s]["reopens_gripper"] for s in labelled]
        if any(r is not None for r in reopened):
            shares = each([None if r is None else 100 * r for r in reopened], "{:.0f} %")
            lines += ["", "Takeovers that begin with the gripper closed and open it within 0.5 s (a grasp undone "
                      f"at once; the demonstrations open only to let go): {shares}."]
        if opened := [r for r in res["rows"] if "openings" in r]:
            kinds = [k for k in opened[0]["openings"][0] if k != "takeovers"]
            lines += ["", f"How each row's round-{self.cfg.round} takeovers begin, at the operator's first frame "
                      f"(per seed; `{OPENINGS[self.cfg.task].__module__}`):", "",
                      f"| variant | takeovers | {' | '.join(k.replace('_', ' ') for k in kinds)} |",
                      "|---|---|" + "---|" * len(kinds)]
            lines += [f"| {r['variant']} | {each([o['takeovers'] for o in r['openings']])} | "
                      f"{' | '.join(each([o[k] for o in r['openings']]) for k in kinds)} |" for r in opened]
        write_text(out / "table.md", "\n".join(lines) + "\n")
        return out / "table.md"
