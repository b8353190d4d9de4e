"""The paper's Algorithm 1, offline: fit a detector per (policy, its training data), score every frame of every
rollout under every policy, keep the distances, draw them.

Each model's detector is fitted on its own training embeddings (all but a `held_out` share of episodes, every
k-th one counted back from the last, so that a merged dataset's held-out episodes hold its demonstrations and
each round's takeovers in their proportions) and its threshold calibrated on those held-out episodes (split
conformal). Distances go to
`distances.parquet` (model, rollout, episode, frame, t, distance, threshold); figures are PNGs: violins per
model, and per trial the distance over time under every model with the camera frames at its peaks.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..choices import check_choice
from ..datasets import DatasetRef
from ..episode_meta import read_episode_meta
from ..policy.embeddings import PolicyEmbedder, embed_dataset_under
from .detector import Detector
from .estimators import ESTIMATORS
from .failure_prediction import own_rollout_prediction
from .learned_risk import LearnedRiskDetector, cross_fitted
from .mahalanobis import MahalanobisDetector
from .policy_features import FEATURE_DETECTORS
from .policy_scores import CALIBRATIONS, POLICY_DETECTORS

logger = logging.getLogger(__name__)


@dataclass
class ModelSpec:
    name: str  # e.g. pi_I_20
    policy: str  # its pretrained_model folder
    repo_id: str  # the dataset it was trained on
    root: str | None = None


@dataclass
class RolloutSpec:
    repo_id: str
    root: str | None = None
    name: str = ""  # default: the repo_id
    policy: str = ""  # the model (ModelSpec.name) that drove these rollouts, if it is one of the models

    @property
    def label(self) -> str:
        return self.name or self.repo_id


# the split `held_out_episodes` makes, named in the keys of the stages that fit detectors (experiment/protocol.py):
# those fitted on the last episodes, before it was named, are not reused
HELD_OUT = "every_kth"


def held_out_episodes(ids: np.ndarray, share: float) -> np.ndarray:
    """A `share` of the episodes `ids` (at least one, all but one at most), every k-th counted back from the
    last. Not the last ones: a merged dataset lists its demonstrations first and each round's takeovers after
    them, and takeovers begin where the driver's own score was high, so calibrating on them alone set round b's
    threshold 2.8 times round a's on rice (no takeover asked for in 77 rollouts) and 1.2 times on trousers."""
    if len(ids) < 2:
        return ids[:0]
    n = min(len(ids) - 1, max(1, math.ceil(share * len(ids))))
    return ids[len(ids) - 1 - np.arange(n) * (len(ids) // n)]


def fit_detectors(spec: ModelSpec, embedder: PolicyEmbedder, estimators: list[str], held_out: float = 0.1,
                  alpha: float = 0.05, ridge: float = 0.0, batch_size: int = 64, policy_scores: list[str] = (),
                  max_calibration: int = 200, calibration: str = "held_out") -> dict[str, Detector]:
    """One detector per estimator on the same embeddings of the model's training data (embedded once), one per
    feature space of the policy's (`unet_mid`, fitted and calibrated as the estimators are), and one per policy
    score, calibrated on at most `max_calibration` frames (each costs policy plans): the held-out episodes'
    frames, or (`calibration="plans"`) the frames where the policy plans in every episode, where its score is
    taken live. A policy score fits nothing, and its policy trained on every episode: holding some out holds out
    nothing, while scoring every frame calibrates on frames it is never asked at (a trial's opening plan among
    them, whose loss runs high)."""
    check_choice("calibration", calibration, CALIBRATIONS)
    x, episodes = embedder.embed_dataset(spec.repo_id, spec.root, batch_size)
    ids, first, which = np.unique(episodes, return_index=True, return_inverse=True)
    held = np.isin(episodes, held_out_episodes(ids, held_out))
    provenance = {"policy": spec.policy, "dataset": spec.repo_id, "model": spec.name}
    out: dict[str, Detector] = {}
    for estimator in estimators:
        out[estimator] = MahalanobisDetector.fit(x[~held], estimator, ridge, **provenance)
        if held.any():
            out[estimator].calibrate(x[held], alpha)
    frame = np.arange(len(x)) - first[which]  # within its episode (a dataset's frames come episode by episode)
    for score in (s for s in policy_scores if s in FEATURE_DETECTORS):  # fitted like the estimators, on features
        out[score] = FEATURE_DETECTORS[score].fit(embedder.policy, spec.policy, x[~held], ridge=ridge,
                                                  info=dict(provenance))
        if held.any():
            out[score].calibrate(x[held], alpha)
    for score in (s for s in policy_scores if s in POLICY_DETECTORS):
        det = out[score] = POLICY_DETECTORS[score].for_policy(embedder.policy, spec.policy, x.shape[1],
                                                                     info=dict(provenance))
        cal = x[held] if calibration == "held_out" else x[frame % det.stride == 0]
        if len(cal):
            det.calibrate(cal[np.linspace(0, len(cal) - 1, min(len(cal), max_calibration)).round().astype(int)],
                          alpha)
            det.info["calibration"]["frames"] = calibration
    for name, det in out.items():
        logger.info("%s: %s on %d × %d embeddings, threshold %.3g", spec.name, name, *x[~held].shape, det.threshold)
    return out


def save_detector(spec: ModelSpec, name: str, out: Path, alpha: float = 0.05, ridge: float = 0.0,
                  calibration: str = "held_out") -> Path:
    """One detector for the model `spec`, fitted and calibrated as Algorithm 1's are (a policy score on the
    frames `calibration` names: `fit_detectors`), saved to `out`: `name` is an estimator (a Mahalanobis detector)
    or a policy score."""
    if name == LearnedRiskDetector.kind:
        raise ValueError(f"a {name} detector is fitted on the rollouts the policy drove, with their outcomes: "
                         f"fit it with rtot-ood --policy_scores='[{name}]' and pass its detectors/{name}/<model>")
    estimators, scores = ([name], []) if name in ESTIMATORS else ([], [name])
    det = fit_detectors(spec, PolicyEmbedder.load(spec.policy), estimators, alpha=alpha, ridge=ridge,
                        policy_scores=scores, calibration=calibration)[name]
    return det.save(out)


def score_rollouts(models: list[ModelSpec], embedders: list[PolicyEmbedder], detectors: list[dict[str, Detector]],
                   rollouts: list[RolloutSpec], batch_size: int = 64, own_only: bool = False,
                   own_detectors: list[dict[str, Detector]] | None = None) -> pd.DataFrame:
    """Scores of rollout frames under every model and detector (`own_only`: each rollout set only under the
    model that drove it; `own_detectors`: detectors that score a rollout set only under the model that drove it).
    A detector with a stride scores the frames where the policy plans."""
    own_detectors = own_detectors or [{} for _ in models]
    rows = []
    for r in rollouts:
        under = [(spec, e, dets | (own if r.policy == spec.name else {}))
                 for spec, e, dets, own in zip(models, embedders, detectors, own_detectors, strict=True)
                 if not own_only or r.policy == spec.name]
        groups: dict[tuple, list] = {}  # models that read alike embed the set in one pass over its frames
        for m in under:
            groups.setdefault(m[1].reads, []).append(m)
        for group in groups.values():
            xs, where = embed_dataset_under([e for _, e, _ in group], r.repo_id, r.root, batch_size)
            where["t"] = where.pop("timestamp")
            for (spec, _, dets), x in zip(group, xs, strict=True):
                for name, det in dets.items():
                    # every frame as a view; a strided score only the frames where the policy plans
                    keep = slice(None) if det.stride == 1 else where["frame_index"] % det.stride == 0
                    rows.append(pd.DataFrame({"estimator": name, "model": spec.name, "rollout": r.label,
                                              **{k: v[keep] for k, v in where.items()},
                                              "distance": det.distance(x[keep]), "threshold": det.threshold}))
    return pd.concat(rows, ignore_index=True)


def learned_risk(spec: ModelSpec, embedder: PolicyEmbedder, own: list[RolloutSpec], alpha: float = 0.05,
                 batch_size: int = 64) -> tuple[LearnedRiskDetector, pd.DataFrame]:
    """The learned risk of a model from the rollouts it drove (`own`, each episode's `success` in its RTOT
    metadata): the detector fitted on every frame, and each frame's out-of-fold score as Algorithm 1's rows
    (the scores it is judged by). Trials are the folds: a rollout's trial seed where the simulator gave one."""
    xs, rows, failed, trials = [], [], [], []
    for r in own:
        meta = read_episode_meta(Path(r.root)) if r.root else {}
        if not meta or any("success" not in m for m in meta.values()):
            raise ValueError(f"{r.label}: a learned risk is fitted on rollouts with outcomes ('success' in "
                             "meta/rtot_episodes.jsonl, as rtot-sim-eval and the experiment record them)")
        (x,), where = embed_dataset_under([embedder], r.repo_id, r.root, batch_size)
        e = where["episode_index"]
        xs.append(x)
        failed.append(np.array([not meta[int(i)]["success"] for i in e]))
        trials.append(np.array([str(meta[int(i)].get("trial", {}).get("seed", f"{r.label}/{i}")) for i in e]))
        where["t"] = where.pop("timestamp")
        rows.append(pd.DataFrame({"estimator": LearnedRiskDetector.kind, "model": spec.name, "rollout": r.label,
                                  **where}))
    x, failed, trials = (np.concatenate(a) for a in (xs, failed, trials))
    det, scores = cross_fitted(x, failed, trials, alpha, policy=spec.policy, model=spec.name,
                               rollouts=[r.label for r in own])
    return det, pd.concat(rows, ignore_index=True).assign(distance=scores, threshold=det.threshold)


def plot_violins(df: pd.DataFrame, path: Path) -> Path:
    models = list(dict.fromkeys(df["model"]))
    fig, ax = plt.subplots(figsize=(max(4.5, 1.6 + 1.4 * len(models)), 4))
    # log10: one policy's rollouts can sit orders of magnitude further out than another's
    ax.violinplot([np.log10(df.loc[df["model"] == m, "distance"].to_numpy()) for m in models], showmedians=True)
    ax.set_xticks(range(1, len(models) + 1), models)
    ax.set_ylabel("log10 Mahalanobis distance")
    ax.set_title("rollout frames under each policy's detector", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _peaks(d: np.ndarray, k: int) -> list[int]:
    """The k highest points, an eighth of the episode (at least 2 frames) apart."""
    gap, picked = max(2, len(d) // 8), []
    for i in np.argsort(d)[::-1]:
        if all(abs(i - j) >= gap for j in picked):
            picked.append(int(i))
        if len(picked) == k:
            break
    return sorted(picked)


def plot_trials(df: pd.DataFrame, rollout: RolloutSpec, out: Path, camera: str | None = None, peaks: int = 3,
                max_episodes: int = 6) -> list[Path]:
    """Per episode of `rollout`: distance over time under every model, and the frames at the first model's peaks
    (the peaks alone where the rollout has no camera: the state lane)."""
    ds = DatasetRef(rollout.repo_id, rollout.root).load()
    camera = camera or next(iter(ds.meta.camera_keys), None)
    sub = df[df["rollout"] == rollout.label]
    paths = []
    for e in sorted(sub["episode_index"].unique())[:max_episodes]:
        ep = sub[sub["episode_index"] == e]
        fig = plt.figure(figsize=(9, 4.8))
        ax = fig.add_axes((0.08, 0.47, 0.9, 0.45) if camera else (0.08, 0.12, 0.9, 0.8))
        first = None
        for m, g in ep.groupby("model", sort=False):
            line, = ax.plot(g["t"], g["distance"], label=m)
            if np.isfinite(g["threshold"].iloc[0]):
                ax.axhline(g["threshold"].iloc[0], ls="--", lw=0.8, color=line.get_color())
            first = g if first is None else first
        top = _peaks(first["distance"].to_numpy(), peaks)
        start = int(ds.meta.episodes["dataset_from_index"][int(e)])
        for j, i in enumerate(top):
            ax.axvline(first["t"].iloc[i], color="k", lw=0.5)
            if camera is None:
                continue
            img = ds[start + int(first["frame_index"].iloc[i])][camera].permute(1, 2, 0).numpy()
            iax = fig.add_axes((0.08 + j * 0.9 / max(1, len(top)), 0.02, 0.9 / max(1, len(top)) - 0.01, 0.27))
            iax.imshow(img)
            iax.set_title(f"t = {first['t'].iloc[i]:.1f} s", fontsize=8)
            iax.axis("off")
        ax.set_xlabel("t [s]")
        ax.set_yscale("log")  # a policy off its data sits orders of magnitude above the threshold
        ax.set_ylabel("Mahalanobis distance")
        ax.legend(fontsize=8)
        ax.set_title(f"{rollout.label}, episode {e}")
        path = out / f"trial_{rollout.label.replace('/', '_')}_{int(e):03d}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def run_algorithm1(models: list[ModelSpec], rollouts: list[RolloutSpec], out: Path,
                   estimators: list[str] = ("mcd",), alpha: float = 0.05, ridge: float = 0.0, batch_size: int = 64,
                   own_rollouts: list[RolloutSpec] = (), trial_plots: int = 6,
                   policy_scores: list[str] = ()) -> pd.DataFrame:
    """Every frame of `rollouts` under every model (and of `own_rollouts` under the model that drove them) for
    every estimator, to `distances.parquet`; the policy's own scores (`policy_scores`, which cost its plans) only
    under the model that drove the rollout, where it plans. The figures use the first estimator and `rollouts`.
    Detectors are saved under `detectors/<estimator or score>/<model>`."""
    out.mkdir(parents=True, exist_ok=True)
    embedders = [PolicyEmbedder.load(spec.policy) for spec in models]  # each policy loaded once
    detectors, policy_detectors = [], []
    for spec, embedder in zip(models, embedders, strict=True):
        dets = fit_detectors(spec, embedder, list(estimators), alpha=alpha, ridge=ridge, batch_size=batch_size,
                             policy_scores=list(policy_scores))
        for name, det in dets.items():
            det.save(out / "detectors" / name / spec.name)
        detectors.append({e: dets[e] for e in estimators})
        policy_detectors.append({s: dets[s] for s in policy_scores if s in dets})
    df = score_rollouts(models, embedders, detectors, rollouts, batch_size, own_detectors=policy_detectors)
    if own_rollouts:
        own = score_rollouts(models, embedders, detectors, list(own_rollouts), batch_size, True, policy_detectors)
        df = pd.concat([df, own], ignore_index=True)
    if LearnedRiskDetector.kind in policy_scores:  # fitted on the rollouts each model drove, judged out of fold
        for spec, embedder in zip(models, embedders, strict=True):
            driven = [r for r in [*rollouts, *own_rollouts] if r.policy == spec.name]
            try:
                det, rows = learned_risk(spec, embedder, driven, alpha, batch_size)
            except ValueError as err:  # e.g. a policy that never failed: no risk to learn, the rest stands
                logger.warning("%s: no learned risk (%s)", spec.name, err)
                continue
            det.save(out / "detectors" / LearnedRiskDetector.kind / spec.name)
            df = pd.concat([df, rows], ignore_index=True)
    df.to_parquet(out / "distances.parquet")
    fps = DatasetRef(rollouts[0].repo_id, rollouts[0].root).info().fps
    pd.DataFrame(own_rollout_prediction(df, [*rollouts, *own_rollouts], [*estimators, *policy_scores],
                                        window=fps)).to_csv(out / "failure_prediction.csv", index=False)
    shown = df[(df["estimator"] == estimators[0]) & df["rollout"].isin([r.label for r in rollouts])]
    plot_violins(shown, out / "violins.png")
    for r in rollouts:
        plot_trials(shown, r, out, max_episodes=trial_plots)
    return df
