"""OOD: the deterministic MCD against scikit-learn's, planted outliers, n <= d, the saved detector; the policy's own
scores (denoising loss, chunk spread) on a LeRobot diffusion policy; failure prediction."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from sklearn.covariance import MinCovDet, empirical_covariance
from sklearn.metrics import roc_auc_score

from lerobot_rtot.episode_meta import write_episode_meta
from lerobot_rtot.lerobot_internals import watch_plans
from lerobot_rtot.ood import DETECTORS, ESTIMATORS, Detector, MahalanobisDetector, det_mcd, load_detector, register
from lerobot_rtot.ood.analysis import ModelSpec, RolloutSpec, fit_detectors, held_out_episodes, run_algorithm1
from lerobot_rtot.ood.failure_prediction import failure_prediction, own_rollout_prediction
from lerobot_rtot.ood.learned_risk import LearnedRiskDetector, cross_fitted
from lerobot_rtot.ood.policy_features import UnetMidDetector
from lerobot_rtot.ood.policy_scores import (
    CALIBRATIONS,
    POLICY_DETECTORS,
    ChunkSpreadDetector,
    DenoisingLossDetector,
    PlanLossDetector,
    PolicyScorer,
)
from lerobot_rtot.policy.embeddings import LiveEmbedding, PolicyEmbedder, embed_dataset_under
from lerobot_rtot.policy.runner import PolicyRunner
from lerobot_rtot.takeover.ood_alert import OodAlert
from lerobot_rtot.training.presets import train_policy
from synthetic import CAM, make


def contaminated(n: int, d: int, outliers: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Correlated Gaussian data with a share of points shifted off the main cloud; returns data and outlier mask."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(d, d)) / np.sqrt(d)
    x = rng.normal(size=(n, d)) @ (a + np.eye(d)) + rng.normal(size=d)
    bad = np.zeros(n, bool)
    bad[: int(outliers * n)] = True
    x[bad] += 4.0 * rng.normal(size=d) + rng.normal(size=(bad.sum(), d))  # a second cloud, far off
    return x, bad


@pytest.mark.parametrize(("n", "d"), [(600, 8), (1500, 32)])
def test_mcd_matches_scikit_learn_where_it_finishes(n, d):
    x, _ = contaminated(n, d, outliers=0.1)
    ours = det_mcd(x)
    ref = MinCovDet(random_state=0).fit(x)
    logdet = lambda support: np.linalg.slogdet(empirical_covariance(x[support]))[1]  # noqa: E731
    assert logdet(ours.raw_support_) <= logdet(ref.raw_support_) + 1e-4  # the MCD objective: at least as good
    assert (ours.support_ != ref.support_).mean() <= 0.01  # the same reweighted support, to a few border points
    scale = np.sqrt(np.diag(ref.covariance_))
    assert np.abs(ours.location_ - ref.location_).max() / scale.min() < 0.02
    assert np.linalg.norm(ours.covariance_ - ref.covariance_) / np.linalg.norm(ref.covariance_) < 0.05
    rel = np.abs(ours.dist_ - ref.dist_) / (ref.dist_ + 1)
    assert np.median(rel) < 0.05 and rel.max() < 0.1


def test_mcd_flags_planted_outliers_that_the_empirical_covariance_hides():
    x, bad = contaminated(2000, 48, outliers=0.2, seed=1)
    ours = det_mcd(x)
    assert not ours.support_[bad].any() and ours.support_[~bad].mean() > 0.95
    plain = MahalanobisDetector.fit(x, "empirical")
    robust = MahalanobisDetector.fit(x, "mcd")
    gap = lambda det: det.distance(x[bad]).min() / np.median(det.distance(x[~bad]))  # noqa: E731
    assert gap(robust) > 2 * gap(plain)  # the outliers inflate the empirical covariance and mask themselves


def test_too_few_samples_say_what_to_do_and_ridge_is_the_regularized_path():
    x = np.random.default_rng(2).normal(size=(40, 64))
    with pytest.raises(ValueError, match="more samples than dimensions"):
        det_mcd(x)
    r = det_mcd(x, ridge=1e-2)
    assert np.isfinite(r.dist_).all() and r.support_.any()
    assert np.isfinite(MahalanobisDetector.fit(x, "oas").distance(x)).all()
    with pytest.raises(ValueError, match="singular"):
        MahalanobisDetector.fit(x, "empirical")
    with pytest.raises(ValueError, match="choose one of"):
        MahalanobisDetector.fit(x, "robust")


def test_detector_saves_its_estimator_and_calibrates_a_threshold(tmp_path):
    rng = np.random.default_rng(3)
    train, held_out, fresh = (rng.normal(size=(k, 16)) for k in (2000, 1000, 4000))
    for name in ESTIMATORS:
        det = MahalanobisDetector.fit(train, name, policy="p")
        det.calibrate(held_out, alpha=0.05)
        assert 0.03 < (det.distance(fresh) > det.threshold).mean() < 0.07
        back = MahalanobisDetector.load(det.save(tmp_path / name))
        assert back.estimator == name and back.info["policy"] == "p" and back.threshold == det.threshold
        np.testing.assert_allclose(back.distance(fresh[:5]), det.distance(fresh[:5]))
    with pytest.raises(ValueError, match="fitted on 16"):
        det.distance(np.zeros(17))


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    """A few-step diffusion policy (tiny preset) on a small camera + state dataset."""
    base = tmp_path_factory.mktemp("emb")
    data = make(base / "data", 1, [12, 9], action_names=("x.vel", "gripper.pos"))
    ckpt = train_policy(data, base / "train", "tiny", tool="lerobot-train")
    return data, ckpt


def test_embeddings_are_the_vector_the_policy_conditions_on(tiny_policy):
    data, ckpt = tiny_policy
    emb = PolicyEmbedder.load(ckpt)
    cfg = emb.config
    x, episodes = emb.embed_dataset(data.repo_id, data.path, batch_size=8)
    state_dim, keypoints = 3, cfg.spatial_softmax_num_keypoints
    assert x.shape == (21, cfg.n_obs_steps * (2 * keypoints + state_dim)) and episodes.tolist() == [0] * 12 + [1] * 9
    seen = []
    inner = emb.policy.diffusion._prepare_global_conditioning
    emb.policy.diffusion._prepare_global_conditioning = lambda b: seen.append(inner(b)) or seen[-1]
    # every frame, through LeRobot's history windows (padded at each episode's start), as the policy plans
    batch = next(iter(torch.utils.data.DataLoader(emb.dataset(data.repo_id, data.path), batch_size=len(x))))
    pre = emb.pre({k: batch[k] for k in cfg.input_features})
    emb.policy.predict_action_chunk(pre)  # the policy's own planning call
    np.testing.assert_allclose(seen[-1].numpy(), x, rtol=1e-5, atol=1e-5)
    # live: after the policy acts on an observation, the vector it planned from or would plan from now, with
    # each observation through the image encoder once (at a plan, none: the plan encoded its history itself)
    live, plans, images = LiveEmbedding(emb.policy), [], []
    watch_plans(emb.policy, lambda cond, _chunk: plans.append(cond))
    encoders = emb.policy.diffusion.rgb_encoder  # one per camera (a ModuleList) or one shared
    for encoder in encoders if isinstance(encoders, torch.nn.ModuleList) else [encoders]:
        encoder.register_forward_hook(lambda _m, args, _out: images.append(len(args[0])))
    emb.policy.reset()
    ds = data.load()
    for i in range(7):
        planned = len(plans)
        emb.policy.select_action(emb.pre({k: ds[i][k].unsqueeze(0) for k in cfg.input_features}))
        did_plan = len(plans) > planned
        assert did_plan == (i % cfg.n_action_steps == 0)
        queues = {k: torch.stack(list(q), dim=1) for k, q in emb.policy._queues.items() if k != "action"}
        full = inner(queues)[0].detach().numpy()  # the whole history encoded anew
        before = sum(images)
        np.testing.assert_allclose(live(), full, rtol=1e-5, atol=1e-5)
        assert sum(images) - before == (0 if did_plan else 1)
        if did_plan:
            np.testing.assert_allclose(plans[-1][0].numpy(), full, rtol=1e-5, atol=1e-5)


def test_policies_that_read_alike_embed_a_dataset_in_one_pass(tiny_policy):
    data, ckpt = tiny_policy
    one, two = PolicyEmbedder.load(ckpt), PolicyEmbedder.load(ckpt)
    with torch.no_grad():  # a different policy reading the same inputs: its own embeddings come out
        for p in two.policy.parameters():
            p.mul_(1.5)
    (x1, x2), where = embed_dataset_under([one, two], data.repo_id, data.path, batch_size=8)
    for emb, x in ((one, x1), (two, x2)):
        alone, eps = emb.embed_dataset(data.repo_id, data.path, batch_size=8)
        np.testing.assert_allclose(x, alone, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(where["episode_index"], eps)
    cols = data.load().hf_dataset.with_format("numpy")  # each row says which frame it embeds
    for k in ("episode_index", "frame_index", "timestamp"):
        np.testing.assert_array_equal(where[k], np.asarray(cols[k]))
    assert not np.allclose(x1, x2)
    two.config.n_obs_steps = 1  # another history: not one pass
    with pytest.raises(ValueError, match="embed each on its own"):
        embed_dataset_under([one, two], data.repo_id, data.path)


@pytest.mark.slow
def test_algorithm1_cli_writes_distances_and_figures(tiny_policy, tmp_path):
    data, ckpt = tiny_policy
    shifted = make(tmp_path / "shifted", 5, [10], action_names=("x.vel", "gripper.pos"))  # states and images off
    cfg = tmp_path / "ood.yaml"
    cfg.write_text(f"""models:
  - {{name: pi_a, policy: {ckpt}, repo_id: {data.repo_id}, root: {data.path}}}
  - {{name: pi_b, policy: {ckpt}, repo_id: {data.repo_id}, root: {data.path}}}
rollouts:
  - {{repo_id: {data.repo_id}, root: {data.path}, name: seen}}
  - {{repo_id: {shifted.repo_id}, root: {shifted.path}, name: shifted}}
estimators: [oas, empirical]
ridge: 0.001
alpha: 0.2
output_dir: {tmp_path / 'out'}
""")
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    subprocess.run([str(Path(sys.executable).parent / "rtot-ood"), f"--config_path={cfg}"], env=env, check=True,
                   capture_output=True)
    df = pd.read_parquet(tmp_path / "out" / "distances.parquet")
    assert len(df) == 2 * 2 * (21 + 10) and set(df["model"]) == {"pi_a", "pi_b"}
    assert set(df["estimator"]) == {"oas", "empirical"}
    med = df[(df["model"] == "pi_a") & (df["estimator"] == "oas")].groupby("rollout")["distance"].median()
    assert med["shifted"] > 3 * med["seen"]
    assert np.isfinite(df["threshold"]).all()  # calibrated on the held-out last episode
    det = MahalanobisDetector.load(tmp_path / "out" / "detectors" / "oas" / "pi_a")
    assert det.estimator == "oas" and det.info["dataset"] == data.repo_id
    pngs = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert pngs == ["trial_seen_000.png", "trial_seen_001.png", "trial_shifted_000.png", "violins.png"]
    assert all((tmp_path / "out" / p).stat().st_size > 10_000 for p in pngs)


@pytest.mark.parametrize("kind", ["oas", "unet_mid", "learned_risk"])
def test_live_distances_match_offline_ones(tiny_policy, kind):
    """The loop's per-tick score (policy runner + detector) equals Algorithm 1's for the same frames: on the
    conditioning, on the features of the runner's own policy (bound when attached), or a learned risk."""
    data, ckpt = tiny_policy
    ds = data.load()
    emb = PolicyEmbedder.load(ckpt)
    x, _ = emb.embed_dataset(data.repo_id, data.path)
    det = {"oas": lambda: MahalanobisDetector.fit(x, "oas"),
           "unet_mid": lambda: UnetMidDetector.fit(emb.policy, str(ckpt), x),
           "learned_risk": lambda: LearnedRiskDetector.fit(x, np.arange(len(x)) % 3 == 0, np.arange(len(x)))}[kind]()
    runner = PolicyRunner(ckpt, ds.features, task="t", robot_type="mock")
    runner.attach_detector(det)
    live = []
    for i in range(6):  # the first episode from its start: the same history padding as offline
        item = ds[i]
        frame = {"observation.state": item["observation.state"].numpy(),
                 CAM: (item[CAM].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)}
        runner.act(frame)
        live.append(runner.ood_distance)
    np.testing.assert_allclose(live, det.distance(x[:6]), rtol=2e-3)


def test_failure_prediction_scores_auroc_tpr_and_lead_time():
    rng = np.random.default_rng(4)
    rows, failed = [], {}
    for e in range(40):
        bad = e % 4 == 0  # 10 failures: their distance climbs from t = 2 s, 1 s before they end
        t = np.arange(0, 3.0, 0.1)
        d = 2 + 0.3 * rng.normal(size=len(t)) + (np.clip(t - 2.0, 0, None) * 8 if bad else 0)
        rows.append(pd.DataFrame({"episode_index": e, "t": t, "distance": d}))
        failed[e] = bad
    reports = {r.score: r for r in failure_prediction(pd.concat(rows), failed, window=3)}
    w = reports["window_max"]
    assert w.auroc == 1.0 and w.tpr_at_5fpr == 1.0 and w.caught == 1.0 and 0.5 < w.lead_time_s < 0.95
    assert reports["cumulative"].auroc > 0.9 and reports["mean"].auroc > 0.9 and (w.n_success, w.n_failure) == (30, 10)
    assert reports["elapsed"].auroc == 0.5  # every episode is 3 s long: time alone tells nothing here
    # failures that happen before the first frame: none can be caught in time, so there is no lead time
    uncaught = failure_prediction(pd.concat(rows), failed, {e: -1.0 for e in failed}, window=3)
    assert all(r.caught == 0.0 and r.lead_time_s is None for r in uncaught)
    with pytest.raises(ValueError, match="both successes and failures"):
        failure_prediction(pd.concat(rows), {e: False for e in failed})


def test_elapsed_time_is_the_baseline_where_failures_run_to_the_time_limit():
    """Successes stop early, failures run on at the same distance: the cumulative distance ranks them by length
    alone, as well as the elapsed time does; the window maximum and the mean, blind to length, cannot tell them
    apart."""
    rows, failed = [], {}
    for e in range(20):
        failed[e] = e % 2 == 1
        t = np.arange(0, 5.0 if failed[e] else 2.0 + 0.1 * e, 0.1)
        rows.append(pd.DataFrame({"episode_index": e, "t": t, "distance": 1.0}))
    reports = {r.score: r for r in failure_prediction(pd.concat(rows), failed, window=3)}
    assert reports["elapsed"].auroc == reports["cumulative"].auroc == 1.0
    assert reports["window_max"].auroc == reports["mean"].auroc == 0.5



def test_at_a_fixed_time_into_the_trial_no_score_wins_by_counting_frames():
    """Failures run to 10 s, successes stop at 3–5 s; the failures' distance is higher from 1 s on, the
    successes' equal to it before. At the end the elapsed time ranks them perfectly; 2 s in it knows nothing,
    while the distance does; 8 s in only failures still run: no AUROC."""
    rows, failed = [], {}
    for e in range(20):
        failed[e] = e % 2 == 1
        t = np.arange(0, 10.0 if failed[e] else 3.0 + 0.1 * e, 0.1)
        d = 1.0 + (np.where(t >= 1.0, 1.0 + 0.01 * e, 0.0) if failed[e] else 0.002 * e)
        rows.append(pd.DataFrame({"episode_index": e, "t": t, "distance": d}))
    reports = {r.score: r for r in failure_prediction(pd.concat(rows), failed, window=3)}
    assert reports["elapsed"].auroc == 1.0 and reports["elapsed"].auroc_at[2.0] == 0.5
    assert reports["window_max"].auroc_at[2.0] == reports["mean"].auroc_at[2.0] == 1.0
    assert all(r.auroc_at[8.0] is None for r in reports.values())

def test_own_rollouts_pool_across_models_as_distance_over_threshold(tmp_path):
    """Two models on different scales: raw distances would rank one model's successes above the other's
    failures; over each model's threshold they separate."""
    rows, specs = [], []
    for model, threshold in (("m1", 2.0), ("m2", 10.0)):
        root = tmp_path / model
        root.mkdir()
        write_episode_meta(root, [{"episode_index": e, "success": e % 2 == 0} for e in range(6)])
        for e in range(6):
            level = threshold * (0.5 if e % 2 == 0 else 1.5)  # successes at half the threshold, failures above it
            rows.append(pd.DataFrame({"estimator": "oas", "model": model, "rollout": f"{model}_eval",
                                      "episode_index": e, "t": np.arange(5) / 10, "distance": level,
                                      "threshold": threshold}))
        specs.append(RolloutSpec(f"local/{model}", str(root), f"{model}_eval", model))
    df = pd.concat(rows)
    window = own_rollout_prediction(df, specs, ["oas"], window=2)[0]
    assert window["auroc"] == 1.0 and (window["n_success"], window["n_failure"]) == (6, 6)
    # the fixed-time AUROCs as columns of their own; no episode runs 2 s, so none is defined
    assert {k: v for k, v in window.items() if k.startswith("auroc_at")} == dict.fromkeys(
        ("auroc_at_2s", "auroc_at_4s", "auroc_at_8s"))
    # two estimators: each its distance scores, the elapsed time once (all episodes last 0.4 s: it tells nothing)
    both = own_rollout_prediction(pd.concat([df, df.assign(estimator="mcd")]), specs, ["oas", "mcd"], window=2)
    assert [(r["estimator"], r["score"]) for r in both] == [
        (e, s) for e in ("oas", "mcd") for s in ("window_max", "cumulative", "mean")] + [(None, "elapsed")]
    assert both[-1]["auroc"] == 0.5 and both[-1]["n_failure"] == 6
    raw = df.assign(episode_index=df["episode_index"] + 6 * (df["model"] == "m2"))  # one id per episode
    outcomes = {e: e % 2 == 1 for e in raw["episode_index"].unique()}
    assert failure_prediction(raw, outcomes, window=2)[0].auroc < 1.0
    assert own_rollout_prediction(df, [RolloutSpec("x", None, "m1_eval")], ["oas"])[0]["undefined"]


def test_a_detector_is_loaded_by_the_kind_its_folder_names(tmp_path):
    """The runner, recorder and evaluations load whatever kind was saved; a folder from before kinds is read as
    Mahalanobis, a kind nobody registered and a folder with no detector are refused with the fix."""
    x = np.random.default_rng(0).normal(size=(200, 4))
    det = MahalanobisDetector.fit(x, "oas")
    det.calibrate(x[:100])
    loaded = load_detector(det.save(tmp_path / "d"))
    assert isinstance(loaded, MahalanobisDetector) and loaded.threshold == det.threshold
    np.testing.assert_allclose(loaded.distance(x[:5]), det.distance(x[:5]))
    meta = json.loads((tmp_path / "d" / "detector.json").read_text())
    assert meta["kind"] == "mahalanobis"
    (tmp_path / "d" / "detector.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "kind"}))
    assert isinstance(load_detector(tmp_path / "d"), MahalanobisDetector)  # written before kinds
    (tmp_path / "d" / "detector.json").write_text(json.dumps({**meta, "kind": "loss"}))
    with pytest.raises(ValueError, match=r"'loss' detector; known kinds: \['chunk_spread', 'denoising_loss', "
                                         r"'learned_risk', 'mahalanobis', 'plan_loss', 'unet_mid'\]"):
        load_detector(tmp_path / "d")
    with pytest.raises(FileNotFoundError, match=r"detector\.json is missing"):
        load_detector(tmp_path / "nothing")


def test_a_new_kind_of_score_needs_only_its_class():
    """The seam a new score uses: subclass Detector, register it; calibration and loading come with it."""

    @register
    class Norm(Detector):
        kind = "norm_test"

        def __init__(self, dim: int = 3, threshold: float = float("nan"), info: dict | None = None) -> None:
            self._dim, self.threshold, self.info = dim, threshold, info or {}

        @property
        def dim(self) -> int:
            return self._dim

        def distance(self, x):
            self.check_dim(np.asarray(x))
            return np.linalg.norm(x, axis=-1)

        def save(self, path):
            path.mkdir(parents=True)
            (path / "detector.json").write_text(json.dumps({"kind": self.kind, "threshold": self.threshold}))
            return path

        @classmethod
        def load(cls, path):
            return cls(threshold=json.loads((path / "detector.json").read_text())["threshold"])

    try:
        norm = Norm()
        x = np.random.default_rng(1).normal(size=(99, 3))
        assert norm.calibrate(x, alpha=0.1) == pytest.approx(np.sort(np.linalg.norm(x, axis=1))[89])
        with pytest.raises(ValueError, match="fitted on 3"):
            norm.distance(np.zeros((2, 4)))
    finally:
        DETECTORS.pop("norm_test")


@pytest.fixture(scope="module")
def state_policy():
    """A LeRobot diffusion policy trained (150 steps, its own loss) where the action is 0.8 × the state, for
    states in [-1, 1]^2: in distribution there, not at 3–6."""
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    torch.manual_seed(0)
    cfg = DiffusionConfig(n_obs_steps=1, horizon=8, n_action_steps=4, down_dims=(16, 32), diffusion_step_embed_dim=16,
                          num_train_timesteps=20, num_inference_steps=20, pretrained_backbone_weights=None,
                          input_features={"observation.state": PolicyFeature(FeatureType.STATE, (1,)),
                                          "observation.environment_state": PolicyFeature(FeatureType.ENV, (1,))},
                          output_features={"action": PolicyFeature(FeatureType.ACTION, (1,))}, device="cpu")
    policy = DiffusionPolicy(cfg)
    opt = torch.optim.Adam(policy.parameters(), 3e-3)
    for _ in range(150):
        s = torch.rand(64, 1, 2) * 2 - 1
        loss, _ = policy.forward({"observation.state": s[..., :1], "observation.environment_state": s[..., 1:],
                                  "action": (0.8 * s[:, :, :1]).expand(64, 8, 1).clone(),
                                  "action_is_pad": torch.zeros(64, 8, dtype=torch.bool)})
        opt.zero_grad()
        loss.backward()
        opt.step()
    return policy.eval()


def test_the_policys_denoising_loss_rises_off_its_data(state_policy):
    """Diff-DAgger's signal on a real LeRobot policy: conditionings it never saw score higher than those it
    was trained on (the spread of its chunks is only recorded: a policy can extrapolate confidently)."""
    rng = np.random.default_rng(1)
    inside = rng.uniform(-1, 1, (32, 2))
    outside = rng.uniform(3, 6, (32, 2)) * rng.choice([-1, 1], (32, 2))
    scorer = PolicyScorer(state_policy)
    loss_in, loss_out = (scorer.score_array(x)["denoising_loss"] for x in (inside, outside))
    assert np.mean(loss_out[:, None] > loss_in[None]) > 0.75  # the AUROC of in against out
    assert np.median(loss_out) > 3 * np.median(loss_in)
    with pytest.raises(ValueError, match="at least 2"):
        ChunkSpreadDetector("ckpt", 2, samples=1)


def test_the_distance_in_the_policys_unet_features_flags_conditionings_off_its_data(state_policy, tmp_path):
    """`unet_mid`: a Mahalanobis model of the U-Net's mid-block features, fitted on training conditionings and
    calibrated on held-out ones, flags conditionings the policy never saw; saved without weights, it scores
    again once bound to its policy, and live as offline."""
    rng = np.random.default_rng(4)
    train, held_out, fresh = (rng.uniform(-1, 1, (n, 2)) for n in (400, 200, 400))
    outside = rng.uniform(3, 6, (100, 2)) * rng.choice([-1, 1], (100, 2))
    det = UnetMidDetector.fit(state_policy, "ckpt/pretrained_model", train, info={"model": "m"})
    assert det.model.dim == state_policy.config.down_dims[-1] and det.dim == 2 and det.stride == 1
    det.calibrate(held_out, alpha=0.05)
    assert (det.distance(fresh) > det.threshold).mean() < 0.12
    # three quadrants of four: the U-Net reads its conditioning through a Mish, which takes inputs far below zero
    # to near zero, so a conditioning far below its data looks to it like one at the data's middle
    flagged = det.distance(outside) > det.threshold
    assert flagged[~(outside < 0).all(1)].mean() > 0.95 and flagged.mean() > 0.7
    loaded = load_detector(det.save(tmp_path / "unet_mid"))
    with pytest.raises(RuntimeError, match="bind it first"):
        loaded.distance(fresh[:3])
    loaded.bind(state_policy)
    assert isinstance(loaded, UnetMidDetector) and loaded.threshold == det.threshold
    np.testing.assert_allclose(loaded.distance(fresh[:5]), det.distance(fresh[:5]), rtol=1e-5)
    assert loaded.distance(fresh[0]) == pytest.approx(det.distance(fresh[:1])[0], rel=1e-5)


def test_a_learned_risk_is_judged_out_of_fold_and_learns_only_what_precedes_failure(tmp_path, caplog):
    """Frames labelled with their trial's outcome: where a feature of the frame tells the outcome the out-of-fold
    risk ranks failed trials above successful ones, where none does it cannot, however well it fits in sample;
    each trial weighs one (a long failed trial does not swamp the successes)."""
    rng = np.random.default_rng(5)
    trials = np.repeat(np.arange(40), np.where(np.arange(40) % 2, 60, 20))  # failed trials run 3x as long
    failed = trials % 2 == 1
    x = rng.normal(size=(len(trials), 6))
    x[:, 0] += 1.5 * failed  # one feature tells
    det, scores = cross_fitted(x, failed, trials, alpha=0.1)
    per_trial = pd.Series(scores).groupby(trials).mean()
    assert roc_auc_score(np.arange(40) % 2 == 1, per_trial) > 0.9
    assert (scores[~failed] > det.threshold).mean() == pytest.approx(0.1, abs=0.03)  # calibrated on successes
    noise = rng.normal(size=x.shape)  # nothing tells: out of fold no better than chance
    _, blind = cross_fitted(noise, failed, trials)
    assert abs(roc_auc_score(np.arange(40) % 2 == 1, pd.Series(blind).groupby(trials).mean()) - 0.5) < 0.2
    balanced = LearnedRiskDetector.fit(noise, failed, trials)  # weighted by trial, not frame: near 0.5 on average
    assert abs(balanced.distance(noise).mean() - 0.5) < 0.1
    back = load_detector(det.save(tmp_path / "risk"))
    np.testing.assert_allclose(back.distance(x[:5]), det.distance(x[:5]))
    assert back.threshold == det.threshold and isinstance(back.distance(x[0]), float)
    OodAlert(det.threshold, meaning=det.alarm).update(1.0, 2.0)  # its alert says what a crossing means here
    assert "over" in caplog.text and "the trial looks like those the policy failed" in caplog.text
    with pytest.raises(ValueError, match="at least 2 failed and 2 successful"):
        cross_fitted(x[trials < 3], failed[trials < 3], trials[trials < 3])
    with pytest.raises(ValueError, match="all succeeded"):
        LearnedRiskDetector.fit(x[~failed], failed[~failed], trials[~failed])


def test_policy_scores_are_seeded_shared_saved_and_bound(state_policy, tmp_path):
    x = np.random.default_rng(2).uniform(-1, 1, (40, 2))
    loss = DenoisingLossDetector.for_policy(state_policy, "ckpt/pretrained_model", 2, info={"model": "m"})
    spread = ChunkSpreadDetector.for_policy(state_policy, "ckpt/pretrained_model", 2)
    assert loss.stride == spread.stride == 4  # where the policy plans: every n_action_steps frames
    assert loss._scorer is spread._scorer  # one sampling serves both scores of a policy
    d = loss.distance(x)
    fresh = PolicyScorer(state_policy).score_array(x)  # seeded: a new scorer draws the same chunks and noise
    np.testing.assert_array_equal(d, fresh["denoising_loss"])
    np.testing.assert_array_equal(spread.distance(x), fresh["chunk_spread"])
    assert isinstance(loss.distance(x[0]), float) and (d > 0).all()
    threshold = loss.calibrate(x, alpha=0.1)
    assert threshold == pytest.approx(np.sort(d)[int(np.ceil(41 * 0.9)) - 1])
    loaded = load_detector(loss.save(tmp_path / "loss"))
    assert isinstance(loaded, DenoisingLossDetector) and loaded.threshold == threshold and loaded.stride == 4
    assert loaded.info == {"model": "m", "calibration": {"alpha": 0.1, "n": 40}}
    with pytest.raises(RuntimeError, match="bind it first"):
        loaded.distance(x)
    loaded.bind(state_policy)
    np.testing.assert_array_equal(loaded.distance(x), d)
    with pytest.raises(ValueError, match="fitted on 2"):
        loaded.distance(np.zeros((1, 3)))


def test_the_runner_scores_where_the_policy_plans_and_acts_as_without_it(tiny_policy):
    """A policy score runs the policy, so the runner takes it every `stride` ticks since a reset (where the
    policy plans) and holds it between; its draws do not touch the policy's own sampling noise."""
    data, ckpt = tiny_policy
    ds = data.load()
    frames = [{"observation.state": ds[i]["observation.state"].numpy(),
               CAM: (ds[i][CAM].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)} for i in range(10)]

    def run(detector=None):
        runner = PolicyRunner(ckpt, ds.features, task="t", robot_type="mock", noise_seed=3)
        if detector is not None:
            runner.attach_detector(detector)
        runner.start_episode(0)
        out = [(runner.act(f), runner.ood_distance) for f in frames]
        return [a for a, _ in out], np.array([d for _, d in out])

    emb = PolicyEmbedder.load(ckpt)
    x, _ = emb.embed_dataset(data.repo_id, data.path)
    det = DenoisingLossDetector.for_policy(emb.policy, str(ckpt), x.shape[1])
    plain, _ = run()
    actions, live = run(det)
    assert actions == plain
    assert det.stride == 4
    np.testing.assert_array_equal(live, np.repeat(live[::4], 4)[:10])  # held between plans
    # one robot: each plan scored alone, as the same frames scored one at a time offline (a batch draws its
    # chunks' step noise for all its rows at once, so a frame's draw depends on its batch)
    np.testing.assert_allclose(live[::4], [det.distance(v) for v in x[:10:4]], rtol=1e-3)


def test_the_live_plan_loss_scores_the_chunk_the_policy_planned_at_no_plan_of_its_own(tiny_policy):
    """`plan_loss` live re-noises the chunk the policy has just sampled for the same conditioning: one sampling
    per plan, the policy's own (`denoising_loss` adds its `samples` more), and the policy acts as without it."""
    data, ckpt = tiny_policy
    ds = data.load()
    frames = [{"observation.state": ds[i]["observation.state"].numpy(),
               CAM: (ds[i][CAM].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)} for i in range(10)]
    dim = PolicyEmbedder.load(ckpt).embed_dataset(data.repo_id, data.path)[0].shape[1]

    def run(kind=None):
        runner = PolicyRunner(ckpt, ds.features, task="t", robot_type="mock", noise_seed=3)
        calls = []
        sample = runner.policy.diffusion.conditional_sample
        runner.policy.diffusion.conditional_sample = lambda *a, **kw: calls.append(1) or sample(*a, **kw)
        if kind is not None:
            runner.attach_detector(POLICY_DETECTORS[kind].for_policy(runner.policy, str(ckpt), dim))
        runner.start_episode(0)
        out = [(runner.act(f), runner.ood_distance) for f in frames]
        return [a for a, _ in out], np.array([d for _, d in out]), len(calls), runner

    plain, _, plans, _ = run()
    actions, live, calls, runner = run("plan_loss")
    assert actions == plain and plans == calls == 3  # ticks 0, 4, 8: the policy's plans and nothing more
    assert run("denoising_loss")[2] == 3 * 2  # each plan, then one sampling of its 4 chunks to score it
    assert np.isfinite(live).all() and (live > 0).all()
    scorer = runner.detector._scorer
    cond, _ = scorer._plan  # the last plan's (tick 8): no sampling of the score's own, so every plan matched
    assert scorer.scores(cond)["denoising_loss"].item() == pytest.approx(live[-1])
    scorer._plan = None  # offline: one chunk sampled as the policy would, a different draw of the same score
    assert scorer.scores(cond)["denoising_loss"].item() != pytest.approx(live[-1])


def test_held_out_episodes_hold_a_merged_datasets_sources_in_their_proportions():
    """A round's dataset lists D_I's demonstrations first, then each round's takeovers: the held-out share is
    spread over them (every k-th episode back from the last), not the last episodes, all takeovers."""
    ids = np.arange(60)  # D_I^20, then D_T^a (20-39), then D_T^b (40-59)
    held = held_out_episodes(ids, 0.1)
    assert sorted(held) == [9, 19, 29, 39, 49, 59]
    assert [np.sum((held >= lo) & (held < lo + 20)) for lo in (0, 20, 40)] == [2, 2, 2]
    assert list(held_out_episodes(np.arange(2), 0.1)) == [1] and not len(held_out_episodes(np.arange(1), 0.1))
    assert len(held_out_episodes(np.arange(45), 0.1)) == 5 and len(set(held_out_episodes(np.arange(45), 0.1))) == 5


def test_a_policy_score_is_calibrated_on_the_held_out_episodes_or_where_the_policy_plans(tiny_policy):
    """`held_out` (the default): every frame of the held-out episode; `plans`: the frames of every episode where
    the policy plans (each episode's first among them), where the score is taken live."""
    data, ckpt = tiny_policy
    spec, embedder = ModelSpec("pi", str(ckpt), data.repo_id, str(data.path)), PolicyEmbedder.load(str(ckpt))
    x, episodes = embedder.embed_dataset(data.repo_id, data.path)
    frame = np.arange(len(x)) - np.searchsorted(episodes, episodes)
    dets = {c: fit_detectors(spec, embedder, [], policy_scores=["plan_loss"], alpha=0.5, calibration=c)["plan_loss"]
            for c in CALIBRATIONS}
    stride = dets["plans"].stride
    frames = {"held_out": x[episodes == episodes.max()], "plans": x[frame % stride == 0]}
    assert 1 < stride < 9 and len(frames["plans"]) == len(range(0, 12, stride)) + len(range(0, 9, stride))
    for calibration, det in dets.items():
        alone = PlanLossDetector.for_policy(embedder.policy, str(ckpt), x.shape[1])
        assert det.threshold == alone.calibrate(frames[calibration], 0.5)
        assert det.info["calibration"] == {"alpha": 0.5, "n": len(frames[calibration]), "frames": calibration}
    with pytest.raises(ValueError, match=r"choose one of \['held_out', 'plans'\]"):
        fit_detectors(spec, embedder, [], policy_scores=["plan_loss"], calibration="every")


def test_algorithm1_scores_each_policys_own_rollouts_with_its_own_scores(tiny_policy, tmp_path):
    """The policy's own scores under the model that drove a rollout set only, where it plans; judged as failure
    predictors beside the distance, the window counted in seconds."""
    data, ckpt = tiny_policy
    rollouts = make(tmp_path / "rollouts", 2, [12, 9, 10, 11], action_names=("x.vel", "gripper.pos"))
    write_episode_meta(rollouts.path, [{"episode_index": e, "success": e % 2 == 0} for e in range(4)])
    models = [ModelSpec(n, str(ckpt), data.repo_id, str(data.path)) for n in ("pi_a", "pi_b")]
    own = RolloutSpec(rollouts.repo_id, str(rollouts.path), "pi_a_eval", "pi_a")
    df = run_algorithm1(models, [own], tmp_path / "out", ["oas"], alpha=0.2, ridge=1e-3, trial_plots=0,
                        policy_scores=["denoising_loss", "chunk_spread", "unet_mid", "learned_risk"])
    mine = df[df["estimator"].isin(["denoising_loss", "chunk_spread"])]
    assert set(mine["model"]) == {"pi_a"} and (mine["frame_index"] % 4 == 0).all()
    assert len(mine) == 2 * sum(len(range(0, n, 4)) for n in (12, 9, 10, 11))
    assert len(df[df["estimator"] == "oas"]) == 2 * 42  # the distance: every frame under both models
    features = df[df["estimator"] == "unet_mid"]  # a distance that reads the policy: every frame, own rollouts
    assert set(features["model"]) == {"pi_a"} and len(features) == 42
    assert np.isfinite(mine["threshold"]).all() and np.isfinite(features["distance"]).all()
    table = pd.read_csv(tmp_path / "out" / "failure_prediction.csv")
    risk = df[df["estimator"] == "learned_risk"]  # fitted on the rollouts a model drove: pi_a's only
    assert set(risk["model"]) == {"pi_a"} and len(risk) == 42 and risk["distance"].between(0, 1).all()
    assert list(dict.fromkeys(table["estimator"].dropna())) == ["oas", "denoising_loss", "chunk_spread", "unet_mid",
                                                                  "learned_risk"]
    assert (tmp_path / "out" / "detectors" / "chunk_spread" / "pi_b" / "detector.json").exists()
    assert isinstance(load_detector(tmp_path / "out" / "detectors" / "unet_mid" / "pi_b"), UnetMidDetector)
    assert load_detector(tmp_path / "out" / "detectors" / "learned_risk" / "pi_a").info["trials"] == 4
    assert not (tmp_path / "out" / "detectors" / "learned_risk" / "pi_b").exists()
