"""The experiment's report: the paper's tables with its published numbers beside ours, bootstrap intervals over
the extended trials, the demonstration-time figure, the per-trial figure, Algorithm 1's figures and the
failure-prediction table; Markdown with PNGs next to it, and `results.json` with every number in it."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..columns import flags
from ..datasets import DatasetRef
from ..episode_meta import read_episode_meta
from ..ood.failure_prediction import AT_S, own_rollout_prediction
from ..schema import INTERVENTION
from ..sim.catalog import ScoreUnit, task_facts
from ..takeover.recorder import Ending
from .config import ExperimentConfig
from .protocol import SPLITS, Protocol, TrainedPolicy, dataset_ref, eval_rollouts

logger = logging.getLogger(__name__)

ENDINGS = (Ending.RELEASE, Ending.ROLLOUT_END, Ending.TIME_LIMIT)  # how a takeover can end, as a round's table says

PAPER_ORDER = ("π_I^20", "π_I^40", "π_IT^a", "π_I^60", "π_IT^b")
PAPER_DEMO_TIME = "the paper (rice): D_IT^b 465.6 s vs D_I^60 869.0 s, 46 % shorter"


def standard_pairs(demos: dict[str, int], drivers: dict[str, str]) -> list[tuple[str, str]]:
    """(policy, against) by name, among the policies in `demos` (name -> demonstrations and takeovers): each π_IT
    against the π_I trained on as many demonstrations (do takeovers beat more demonstrations?; the fewest at least
    as many, so a round that kept fewer takeovers than it asked for meets the π_I^N it was to match), then against
    the policy its round deployed (`drivers`: did its takeovers add to that policy?)."""
    by_demos = sorted((d, n) for n, d in demos.items() if n.startswith("pi_I_"))

    def as_many(d: int) -> str | None:
        return next((n for dd, n in by_demos if dd >= d), None)

    return [(n, ref) for n, d in demos.items() if n.startswith("pi_IT")
            for ref in dict.fromkeys((as_many(d), drivers.get(n))) if ref in demos]


def paired(policies: list, evals: dict[tuple[str, str], dict[str, Any]], reused: dict[str, dict[str, Any]],
           drivers: dict[str, str]) -> list[tuple[str, str, np.ndarray]]:
    """(policy, against, per-trial difference on the extended trials): the `standard_pairs` and, in a run that
    reuses another's stages (`reused`, the ablation), each policy it trained anew against the same policy of that
    run, evaluated on the same trials."""
    def diff(a: dict[str, Any], b: dict[str, Any]) -> np.ndarray:
        return np.array(a["scores"], float) - np.array(b["scores"], float)

    by_name = {p.name: p for p in policies}
    out = [(by_name[a].label, by_name[b].label, diff(evals[a, "extended"], evals[b, "extended"]))
           for a, b in standard_pairs({p.name: p.demos for p in policies}, drivers)]
    for p in policies:
        mine, other = evals[p.name, "extended"], reused.get(f"eval_{p.name}_extended", {})
        if "seconds" in other and other["key"] != mine["key"] and other["seeds"] == mine["seeds"]:
            out.append((p.label, f"{p.label} of the reused run", diff(mine, other)))
    return out


def plot_expert_time(points: list[dict[str, Any]], path: Path, title: str, unit: ScoreUnit) -> Path:
    """Score against the seconds the expert drove in each policy's training data (a takeover's operator frames;
    its context frames are the policy's): π_I^N a line, what more demonstrations buy; π_IT^r points, what
    takeovers buy for the same seconds. `points`: label, takeovers (bool), expert_s, mean, ci."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for takeovers, style in ((False, {"color": "C0", "marker": "o", "ls": "-"}),
                             (True, {"color": "C1", "marker": "s", "ls": "none"})):
        pts = sorted((p for p in points if p["takeovers"] == takeovers), key=lambda p: p["expert_s"])
        if not pts:
            continue
        x, y = np.array([p["expert_s"] for p in pts]), np.array([p["mean"] for p in pts])
        err = np.abs(np.array([p["ci"] for p in pts], float).T - y)
        ax.errorbar(x, unit.scale * y, yerr=unit.scale * err, capsize=3,
                    label="π_IT (takeovers)" if takeovers else "π_I^N", **style)
        for p, xi, yi in zip(pts, x, y, strict=True):
            ax.annotate(p["label"], (xi, unit.scale * yi), textcoords="offset points", xytext=(5, -12), fontsize=8)
    ax.set_xlabel("seconds the expert drove in the training data")
    ax.set_ylabel(f"{unit.axis}, extended trials [{unit.symbol}]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def bootstrap_ci(x: np.ndarray, n: int, rng: np.random.Generator) -> tuple[float, float]:
    """95 % percentile interval of the mean of `x`: trials, or (seeds, trials) on the same trials. Seeds are
    resampled, then trials (the same trials in every seed, so a paired difference stays paired): the interval
    holds both the trials' and the training runs' variation."""
    x = np.atleast_2d(np.asarray(x, float))
    k, t = x.shape
    rows, cols = rng.integers(0, k, (n, k, 1)), rng.integers(0, t, (n, 1, t))
    means = x[rows, cols].mean(axis=(1, 2))
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


class Report:
    def __init__(self, proto: Protocol, policies: list[TrainedPolicy], evals: dict[tuple[str, str], dict[str, Any]],
                 ood: dict[str, Any]) -> None:
        self.cfg: ExperimentConfig = proto.cfg
        self.proto, self.policies, self.evals, self.ood_dir = proto, policies, evals, Path(ood["dir"])
        self.reused = proto.stages.reused  # the stages of the run this one reuses (the ablation's main run)
        self.out = self.cfg.output_dir / "report"
        self.rng = np.random.default_rng(self.cfg.seed)
        self.facts = task_facts(self.cfg.task)
        self.unit = self.facts.score

    def paper_value(self, policy: TrainedPolicy) -> str:
        """The paper's number for the policy in the same place of the protocol (π_I^2 of a smoke run stands
        where π_I^20 stands; with more π_I^N than the paper's, the policies it names); "—" where the protocol's
        shape or the camera differs from the paper's."""
        labels = [p.label for p in self.policies]
        roles = (dict(zip(labels, PAPER_ORDER, strict=True)) if len(labels) == len(PAPER_ORDER)
                 else {label: label for label in labels if label in PAPER_ORDER})
        published = self.facts.paper.get(self.cfg.camera, {})
        if self.cfg.rounds != ["a", "b"] or not published or policy.label not in roles:
            return "—"
        return self.unit.fmt(*published[roles[policy.label]], exact=True)

    # numbers --------------------------------------------------------------------------------------------------

    def scores(self, seconds: dict[str, np.ndarray], expert: dict[str, float]) -> dict[str, dict[str, Any]]:
        """`seconds`: per demonstration, `expert`: the seconds the expert drove, both by dataset repo_id (every
        policy's training set among them)."""
        out = {}
        for p in self.policies:
            paper = np.array(self.evals[p.name, "paper"]["scores"], float)
            ext = np.array(self.evals[p.name, "extended"]["scores"], float)
            out[p.name] = {"label": p.label, "demos": p.demos, "demo_s": seconds[p.dataset.repo_id].sum(),
                           "expert_s": expert[p.dataset.repo_id],
                           "paper_mean": paper.mean(), "paper_std": paper.std(), "extended_mean": ext.mean(),
                           "extended_ci": bootstrap_ci(ext, self.cfg.bootstrap, self.rng), "n_extended": len(ext)}
        return out

    def trials(self) -> dict[str, dict[str, dict[str, list]]]:
        """Every trial's score by policy and split, with the trial seeds: every table recomputes from these."""
        return {p.name: {split: {k: self.evals[p.name, split][k] for k in ("seeds", "scores", "frames")}
                         for split in SPLITS} for p in self.policies}

    def comparisons(self) -> list[dict[str, Any]]:
        """The paired differences over the same extended trials, with their intervals."""
        return [{"policy": p, "against": ref, "diff": d.mean(), "ci": bootstrap_ci(d, self.cfg.bootstrap, self.rng),
                 "diffs": d.tolist()} for p, ref, d in paired(self.policies, self.evals, self.reused,
                                                         self.cfg.round_drivers)]

    @staticmethod
    def seconds(ref: DatasetRef) -> np.ndarray:
        meta = ref.meta()
        return np.asarray(meta.episodes["length"], float) / meta.fps

    @staticmethod
    def operator_seconds(ref: DatasetRef) -> float:
        """Seconds the operator drove (a takeover's context frames are the policy's)."""
        ds = ref.load()
        return float(flags(ds, INTERVENTION).sum() / ds.fps)

    def demo_refs(self) -> dict[str, DatasetRef]:
        """Each initial set, each round's takeovers, each training union: where the stages put them (a reused
        stage's datasets are the other run's)."""
        c, log = self.cfg, self.proto.stages.log
        refs = {f"D_I^{n}": dataset_ref(log[f"subset_{n}"]) for n in c.subsets}
        refs[f"D_I^{c.demos}"] = dataset_ref(log["collect"])
        for r in c.rounds:
            refs[f"D_T^{r}"] = dataset_ref(log[f"round_{r}"]["takeovers"])
            refs[f"D_IT^{r}"] = dataset_ref(log[f"round_{r}"])
        return refs

    def rounds(self) -> list[dict[str, Any]]:
        """Each round's collection: rollouts played, takeovers kept and discarded, how the kept ones ended (handed
        back, the trial done under the operator, or cut by the clock mid-correction: what
        `--keep_unfinished_takeovers` and `--takeover_overtime_s` act on), how many trials they came from (one
        failing rollout rescued again and again shows here), and, where the round played only the trials its
        driver fails alone, how many of the candidates those were."""
        log, out = self.proto.stages.log, []
        for r in self.cfg.rounds:
            stage, alone = log[f"round_{r}"], log.get(f"alone_{r}")
            meta = read_episode_meta(dataset_ref(stage["takeovers"]).path).values()
            seeds = {m["trial"]["seed"] for m in meta if "trial" in m}  # rounds from before takeovers named theirs
            ended = {k.value: sum(m.get("reason") == k for m in meta) for k in ENDINGS}
            out.append({"round": r, **stage.get("collected", {}), "trials": len(seeds) if seeds else None,
                        "ended": ended if sum(ended.values()) else None,
                        **({"alone_failed": sum(not ok for ok in alone["successes"]),
                            "alone_candidates": len(alone["successes"])} if alone else {})})
        return out

    def failure_table(self) -> list[dict[str, Any]]:
        """Every policy's own rollouts (paper + extended trials), pooled, per estimator and policy score scored."""
        df = pd.read_parquet(self.ood_dir / "distances.parquet")
        own = [r for split in SPLITS for r in eval_rollouts(self.policies, self.evals, split)]
        scored = list(dict.fromkeys(df["estimator"]))  # the estimators, then the policy's own scores if run
        return own_rollout_prediction(df, own, scored, window=self.proto.robot("report").fps)  # 1 s

    # figures ----------------------------------------------------------------------------------------------------

    def plot_demo_time(self, sets: dict[str, np.ndarray], path: Path) -> Path:
        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [3, 2]})
        names = list(sets)
        a.boxplot([sets[n] for n in names], showfliers=False)
        for i, n in enumerate(names, 1):
            a.scatter(np.full(len(sets[n]), i) + self.rng.uniform(-0.15, 0.15, len(sets[n])), sets[n], s=8, alpha=0.6)
        a.set_xticks(range(1, len(names) + 1), names, rotation=30)
        a.set_ylabel("seconds per demonstration")
        train = [n for n in names if not n.startswith("D_T")]
        totals = [sets[n].sum() for n in train]
        b.bar(train, totals, color=["C0" if n.startswith("D_I^") else "C1" for n in train])
        for i, t in enumerate(totals):
            b.text(i, t, f"{t:.0f}", ha="center", va="bottom", fontsize=8)
        b.set_ylabel("total demonstration time [s]")
        b.tick_params(axis="x", rotation=30)
        fig.suptitle(f"{self.cfg.task}: demonstration time per training set", fontsize=10)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return path

    def plot_trials(self, path: Path) -> Path:
        """Score per paper trial per policy."""
        grid = np.array([self.evals[p.name, "paper"]["scores"] for p in self.policies], float)
        seeds = self.evals[self.policies[0].name, "paper"]["seeds"]
        fig, ax = plt.subplots(figsize=(1.2 + 0.7 * grid.shape[1], 0.9 + 0.5 * len(self.policies)))
        top = self.unit.top or max(1.0, grid.max())
        im = ax.imshow(grid, cmap="viridis", vmin=0, vmax=top, aspect="auto")
        for (i, j), v in np.ndenumerate(grid):
            ax.text(j, i, format(v, self.unit.cell), ha="center", va="center", fontsize=7,
                    color="w" if v < 0.5 * (grid.max() or 1) else "k")
        ax.set_yticks(range(len(self.policies)), [p.label for p in self.policies])
        ax.set_xticks(range(len(seeds)), [str(s - seeds[0] + 1) for s in seeds])
        ax.set_xlabel("paper trial")
        fig.colorbar(im, ax=ax, label=self.unit.axis)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return path

    # the report ---------------------------------------------------------------------------------------------------

    def results(self) -> dict[str, Any]:
        """Every number of the report (its results.json); the markdown is rendered from these alone."""
        refs = self.demo_refs()
        sets = {n: self.seconds(ref) for n, ref in refs.items()}
        operator = {n: self.operator_seconds(ref) for n, ref in refs.items()}
        scores = self.scores({ref.repo_id: sets[n] for n, ref in refs.items()},  # before comparisons: one rng
                             {ref.repo_id: operator[n] for n, ref in refs.items()})
        return {"scores": scores, "comparisons": self.comparisons(), "trials": self.trials(), "rounds": self.rounds(),
                "demo_seconds": {n: v.tolist() for n, v in sets.items()}, "operator_seconds": operator,
                "failure_prediction": self.failure_table(), "stage_seconds": self.proto.stages.seconds(),
                "reused_stages": [n for n, s in self.proto.stages.log.items() if s.get("reused")]}

    def write(self) -> Path:
        shutil.rmtree(self.out, ignore_errors=True)
        self.out.mkdir(parents=True)
        results = self.results()
        self.plot_demo_time({n: np.asarray(v) for n, v in results["demo_seconds"].items()}, self.out / "demo_time.png")
        self.plot_trials(self.out / "trials.png")
        plot_expert_time([{**s, "takeovers": name.startswith("pi_IT"), "mean": s["extended_mean"],
                           "ci": s["extended_ci"]} for name, s in results["scores"].items()],
                         self.out / "expert_time.png", f"{self.cfg.task}, {self.cfg.view}: seed {self.cfg.seed}",
                         self.unit)
        figures = [shutil.copy2(p, self.out / p.name) for p in sorted(self.ood_dir.glob("*.png"))]
        path = self.out / "report.md"
        path.write_text(self.markdown(results, [Path(f).name for f in figures]))
        (self.out / "results.json").write_text(json.dumps(results, indent=2, default=float))
        logger.info("report: %s", path)
        return path

    def markdown(self, r: dict[str, Any], figures: list[str]) -> str:
        c = self.cfg
        sets = {n: np.asarray(v) for n, v in r["demo_seconds"].items()}
        n_ext = c.eval_extended
        context = "masked" if c.context == "mask" else "imitated (the ablation)"
        lines = [f"# RTOT in simulation: {c.task}, {c.view}", "",
                 f"{c.embodiment} gripper, {f'{c.image_size} px' if c.cameras else 'no camera'}, training preset "
                 f"`{self.proto.train_file.name}`"
                 f"{f' at {c.train_steps} steps' if c.train_steps else ''}, context actions {context}, "
                 f"{c.takeovers} takeovers per round. Datasets in the local hub `{c.hub}`.", "",
                 f"## Task score ({self.unit.heading})", "",
                 f"| model | # demos | demo time [s] | paper trials ({c.eval_paper}) | the paper | "
                 f"extended trials ({n_ext}), 95 % CI |", "|---|---|---|---|---|---|"]
        for p, s in zip(self.policies, r["scores"].values(), strict=True):
            lo, hi = s["extended_ci"]
            lines.append(f"| {s['label']} | {s['demos']} | {s['demo_s']:.1f} | "
                         f"{self.unit.fmt(s['paper_mean'], s['paper_std'])} | {self.paper_value(p)} | "
                         f"{self.unit.fmt(s['extended_mean'])} [{self.unit.fmt(lo)}, {self.unit.fmt(hi)}] |")
        lines += ["", "![](expert_time.png)", "",
                  "Paired differences on the extended trials (same trial configurations):", "",
                  "| policy | against | difference | 95 % CI |", "|---|---|---|---|"]
        lines += [f"| {d['policy']} | {d['against']} | {self.unit.fmt(d['diff'])} | [{self.unit.fmt(d['ci'][0])}, "
                  f"{self.unit.fmt(d['ci'][1])}] |" for d in r["comparisons"]]
        total = {n: v.sum() for n, v in sets.items()}
        lines += ["", "## Demonstration time", "", "![](demo_time.png)", ""]
        if c.rounds:  # without rounds (--rounds='[]': the π_I alone) there is no union to set against D_I
            last_it, full = f"D_IT^{c.rounds[-1]}", f"D_I^{c.demos}"
            lines += [f"{last_it}: {total[last_it]:.1f} s vs {full}: {total[full]:.1f} s "
                      f"({abs(100 * (1 - total[last_it] / total[full])):.0f} % "
                      f"{'shorter' if total[last_it] <= total[full] else 'longer'}); {PAPER_DEMO_TIME}.", ""]
        lines += ["| dataset | demos | total [s] | mean [s] | operator [s] |", "|---|---|---|---|---|"]
        lines += [f"| {n} | {len(v)} | {v.sum():.1f} | {v.mean():.2f} | {r['operator_seconds'][n]:.1f} |"
                  for n, v in sets.items()]
        lines += ["", "(operator: the seconds the operator drove; the rest of a takeover is its pre-takeover context, "
                  "the policy's frames)"]
        if r["rounds"]:
            lines += ["", "| round | rollouts | takeovers kept | discarded | kept, ended: handed back / trial done / "
                      "cut by the clock | trials they came from | trials its driver fails alone |",
                      "|---|---|---|---|---|---|---|"]
            for d in r["rounds"]:
                alone = (f"{d['alone_failed']} of {d['alone_candidates']} (the round plays those)"
                         if "alone_failed" in d else "—")
                ended = " / ".join(str(d["ended"][k.value]) for k in ENDINGS) if d.get("ended") else "—"
                lines.append(f"| {d['round']} | {d.get('rollouts', '—')} | {d.get('episodes', '—')} | "
                             f"{d.get('discarded', '—')} | {ended} | {d['trials'] or '—'} | {alone} |")
        lines += ["", "## Per trial", "", "![](trials.png)", "", "## Out of distribution (Algorithm 1)", "",
                  f"Each policy's detector (`{c.estimators[0]}`, threshold at {100 * (1 - c.ood_alpha):.0f} % of "
                  "held-out training frames) on every policy's paper-trial rollouts:", ""]
        lines += [f"![]({f})" for f in figures]
        at = [f"auroc_at_{a:g}s" for a in AT_S]
        lines += ["", "Does the distance predict failure? Every policy's own rollouts (paper + extended), distance "
                  "over its threshold, pooled; `mean` is the distance's mean so far, blind to the episode's length, "
                  "and `elapsed` the time alone, the baseline that knows no distance. The AUROC at the end of each "
                  f"trial, and at {', '.join(f'{a:g}' for a in AT_S)} s into it over the trials still running then, "
                  "where no score can win by counting frames:", "",
                  f"| estimator | score | AUROC | AUROC at {' / '.join(f'{a:g}' for a in AT_S)} s | TPR at 5 % FPR | "
                  "lead time [s] | failures caught | successes | failures |", "|---|---|---|---|---|---|---|---|---|"]
        for f in r["failure_prediction"]:
            if "undefined" in f:
                lines.append(f"| {f['estimator'] or '—'} | — | undefined: {f['undefined']} | | | | | | |")
            else:
                lead = "—" if f["lead_time_s"] is None else f"{f['lead_time_s']:.1f}"  # None: no failure caught
                early = " / ".join("—" if f[k] is None else f"{f[k]:.2f}" for k in at)  # None: one outcome only
                lines.append(f"| {f['estimator'] or '—'} | {f['score']} | {f['auroc']:.3f} | {early} | "
                             f"{f['tpr_at_5fpr']:.2f} | {lead} | {100 * f['caught']:.0f} % | {f['n_success']} | "
                             f"{f['n_failure']} |")
        lines += ["", "## Time per stage", ""]
        if r["reused_stages"]:
            lines += [f"Stages marked reused are `{c.reuse}`'s, taken with the same inputs (their seconds are "
                      "that run's).", ""]
        lines += ["| stage | seconds |", "|---|---|"]
        lines += [f"| {n}{' (reused)' if n in r['reused_stages'] else ''} | {s:.0f} |"
                  for n, s in r["stage_seconds"].items()]
        return "\n".join(lines) + "\n"
