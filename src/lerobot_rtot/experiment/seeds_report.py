"""The report over seeds: every policy trained once per seed on the same data and evaluated on the same trials;
per-seed rows, trials pooled across seeds, intervals and paired differences that resample seeds and trials.

It reads each seed's own report (`seed_<s>/report/results.json`), nothing else: seeds run in separate sessions
or on separate machines pool as well as seeds run in one go."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.catalog import task_facts
from .config import ExperimentConfig
from .report import bootstrap_ci, plot_expert_time, standard_pairs

logger = logging.getLogger(__name__)
CURVE = "π_I^N at its expert seconds"


def seed_results(cfg: ExperimentConfig) -> dict[int, dict[str, Any]]:
    """Each seed's results.json, by seed; an error that names the missing ones and how to make them."""
    paths = {s: cfg.for_seed(s).output_dir / "report" / "results.json" for s in cfg.seeds}
    if missing := [f"{s} ({p})" for s, p in paths.items() if not p.is_file()]:
        raise FileNotFoundError(f"no report for seed {', '.join(missing)}: run them (the same command without "
                                "--report_only) or copy their report/ folder from where they ran")
    return {s: json.loads(p.read_text()) for s, p in paths.items()}


class SeedsReport:
    def __init__(self, cfg: ExperimentConfig, runs: dict[int, dict[str, Any]]) -> None:
        """`runs`: each seed's results.json (what `Report.write` leaves in its report/), by seed."""
        self.cfg, self.runs = cfg, runs
        self.out = Path(cfg.output_dir) / "report"
        self.rng = np.random.default_rng(cfg.seed)
        self.unit = task_facts(cfg.task).score
        self.first = next(iter(runs.values()))
        self.policies = self.first["scores"]  # name -> label, demos, ... in the report's order
        # in any order: a round that kept fewer takeovers sorts before the π_I^N it is to match
        if any(set(r["scores"]) != set(self.policies) for r in runs.values()):
            raise ValueError("the seeds' runs trained different policies "
                             f"({ {s: list(r['scores']) for s, r in runs.items()} })")

    def grid(self, policy: str, split: str) -> np.ndarray:
        """(seeds, trials) scores; every seed's run evaluates the same trials, in the same order."""
        rows = [r["trials"][policy][split] for r in self.runs.values()]
        if any(row["seeds"] != rows[0]["seeds"] for row in rows):
            raise ValueError(f"{policy} on {split}: the seeds' runs evaluated different trials")
        return np.array([row["scores"] for row in rows], float)

    def against_the_curve(self) -> dict[tuple[str, str], np.ndarray]:
        """Each π_IT minus the π_I^N curve at the seconds the expert drove in its data, (seeds, trials): judged
        against what as many expert seconds of demonstrations buy, not one π_I. Only where every seed's π_I^N
        bracket those seconds (no extrapolation) and the runs recorded them."""
        curve = [n for n in self.policies if n.startswith("pi_I_")]
        out = {}
        for name in (n for n in self.policies if n.startswith("pi_IT")):
            rows = []
            for r in self.runs.values():
                s = {n: r["scores"][n].get("expert_s") for n in [*curve, name]}
                if None in s.values() or not min(s[n] for n in curve) <= s[name] <= max(s[n] for n in curve):
                    break
                lo = max((n for n in curve if s[n] <= s[name]), key=s.get)
                hi = min((n for n in curve if s[n] >= s[name]), key=s.get)
                w = (s[name] - s[lo]) / (s[hi] - s[lo]) if s[hi] > s[lo] else 0.0
                scores = {n: np.array(r["trials"][n]["extended"]["scores"], float) for n in (name, lo, hi)}
                rows.append(scores[name] - ((1 - w) * scores[lo] + w * scores[hi]))
            else:
                out[self.policies[name]["label"], CURVE] = np.array(rows)
        return out

    def write(self) -> Path:
        c, fmt, seeds = self.cfg, self.unit.fmt, list(self.runs)
        self.out.mkdir(parents=True, exist_ok=True)
        lines = [f"# RTOT in simulation: {c.task}, {c.view}, {len(seeds)} seeds", "",
                 f"Every policy trained once per seed ({', '.join(map(str, seeds))}: initialization and data order; "
                 "the takeover rounds run each seed's own policies) and evaluated on the same trials. Per-seed "
                 f"reports: {', '.join(f'[seed {s}](../seed_{s}/report/report.md)' for s in seeds)}.", "",
                 "## Task score", "",
                 f"| model | # demos | {' | '.join(f'seed {s}: paper / extended' for s in seeds)} | "
                 f"all seeds, paper ({c.eval_paper} × {len(seeds)}) | all seeds, extended ({c.eval_extended} × "
                 f"{len(seeds)}), 95 % CI |", "|---|---|" + "---|" * (len(seeds) + 2)]
        results: dict[str, Any] = {"seeds": seeds, "policies": {}, "comparisons": []}
        for name, p in self.policies.items():
            paper, ext = self.grid(name, "paper"), self.grid(name, "extended")
            lo, hi = bootstrap_ci(ext, c.bootstrap, self.rng)
            per_seed = " | ".join(f"{fmt(a.mean())} / {fmt(b.mean())}" for a, b in zip(paper, ext, strict=True))
            lines.append(f"| {p['label']} | {p['demos']} | {per_seed} | {fmt(paper.mean())} | "
                         f"{fmt(ext.mean())} [{fmt(lo)}, {fmt(hi)}] |")
            results["policies"][name] = {
                "label": p["label"], "demos": p["demos"], "paper_mean": paper.mean(), "extended_mean": ext.mean(),
                "extended_ci": (lo, hi),
                "trials": {split: {"seeds": self.first["trials"][name][split]["seeds"],
                                   "scores_by_seed": dict(zip(map(str, seeds), grid.tolist(), strict=True))}
                           for split, grid in (("paper", paper), ("extended", ext))}}
        if all("expert_s" in p for r in self.runs.values() for p in r["scores"].values()):  # older runs lack it
            points = [{"label": p["label"], "takeovers": name.startswith("pi_IT"), "mean": p["extended_mean"],
                       "ci": p["extended_ci"],
                       "expert_s": float(np.mean([r["scores"][name]["expert_s"] for r in self.runs.values()]))}
                      for name, p in results["policies"].items()]
            plot_expert_time(points, self.out / "expert_time.png", f"{c.task}, {c.view}: {len(seeds)} seeds "
                             "(seconds: their mean)", self.unit)
            lines += ["", "![](expert_time.png)"]
        lines += ["", "Paired differences over the same extended trials, seeds and trials resampled:", "",
                  "| policy | against | difference | 95 % CI | per seed |", "|---|---|---|---|---|"]
        labels = {n: p["label"] for n, p in self.policies.items()}
        pairs = {(labels[a], labels[b]): self.grid(a, "extended") - self.grid(b, "extended")  # (seeds, trials)
                 for a, b in standard_pairs({n: p["demos"] for n, p in self.policies.items()}, c.round_drivers)}
        # the rest (an ablation's policies against the run it reused) as each seed's own report paired them
        by_seed = [{(d["policy"], d["against"]): d["diffs"] for d in r["comparisons"]
                    if (d["policy"], d["against"]) not in pairs} for r in self.runs.values()]
        # a pair only some seeds compare (a seed whose reused run stopped before the round) is left to their reports
        common = [pair for pair in by_seed[0] if all(pair in own for own in by_seed)]
        some_seeds = {pair: [s for s, own in zip(seeds, by_seed, strict=True) if pair in own]
                      for own in by_seed for pair in own if pair not in common}
        pairs |= {pair: np.array([own[pair] for own in by_seed], float) for pair in common}
        pairs |= self.against_the_curve()
        for (label, against), d in pairs.items():
            lo, hi = bootstrap_ci(d, c.bootstrap, self.rng)
            lines.append(f"| {label} | {against} | {fmt(d.mean())} | [{fmt(lo)}, {fmt(hi)}] | "
                         f"{', '.join(fmt(x) for x in d.mean(axis=1))} |")
            results["comparisons"].append({"policy": label, "against": against, "diff": d.mean(),
                                           "ci": (lo, hi), "per_seed": d.mean(axis=1).tolist()})
        if some_seeds:
            left = "; ".join(f"{a} against {b} (seed {', '.join(map(str, have))})"
                             for (a, b), have in some_seeds.items())
            logger.warning("not pooled, as not every seed's run compares them (each seed's own report has them): %s "
                           "— a seed without the run it reuses? Run that seed of it to pool them", left)
            lines += ["", f"Not pooled, as only some seeds' runs compare them (see those seeds' reports): {left}."]
        if any(against == CURVE for _, against in pairs):
            lines += ["", f"*{CURVE}*: per seed and trial, the two π_I^N whose data bracket the seconds the expert "
                      "drove in the π_IT's (its demonstrations and the operator's frames), interpolated linearly in "
                      "those seconds: what as many seconds of demonstrations would have scored, read off the curve."]
        path = self.out / "report.md"
        path.write_text("\n".join(lines) + "\n")
        (self.out / "results.json").write_text(json.dumps(results, indent=2, default=float))
        logger.info("report over %d seeds: %s", len(seeds), path)
        return path
