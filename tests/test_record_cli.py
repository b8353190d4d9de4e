"""`rtot-record` in simulation: trigger-gated demos, then takeovers by the simulated operator on a policy."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.datasets import LeRobotDataset

from lerobot_rtot.datasets.spool import interrupted
from lerobot_rtot.episode_meta import SPOOL, read_episode_meta
from lerobot_rtot.recording.record import RtotRecordConfig, rtot_record
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.schema import CONTEXT, INTERVENTION, POLICY_ACTION
from lerobot_rtot.sim.trials import SPLITS
from lerobot_rtot.teleoperators.sim_expert import SimExpertConfig
from synthetic import nan_free

pytestmark = pytest.mark.slow  # every test here runs rtot-record, rtot-train or rtot-round
BIN = Path(sys.executable).parent
ENV = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
TASK = "Put the pen into the box."


def cli(*args: str, cwd: Path, ok: bool | None = True) -> subprocess.CompletedProcess:
    """Run an installed command; `ok`: whether it must succeed (None: either)."""
    p = subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, env=ENV, capture_output=True, text=True,
                       timeout=600)
    assert ok is None or (p.returncode == 0) == ok, (
        f"{args[0]} rc={p.returncode}:\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}")
    return p


def sim_args(root: Path, repo: str, episodes: int, size: int = 64) -> list[str]:
    return ["--robot.type=rtot_sim", "--robot.id=s", f"--robot.image_size={size}", "--teleop.robot_id=s",
            f"--dataset.repo_id={repo}", f"--dataset.root={root}", f"--dataset.num_episodes={episodes}",
            "--dataset.episode_time_s=15", "--dataset.fps=10", f"--dataset.single_task={TASK}",
            "--dataset.push_to_hub=false", "--play_sounds=false"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("rtot") / "demos"
    cfg = RtotRecordConfig(robot=RtotSimConfig(id="s", image_size=64), teleop=SimExpertConfig(robot_id="s"),
                           dataset=DatasetRecordConfig(repo_id="local/demos", root=str(root), num_episodes=3,
                                                       episode_time_s=15, fps=10, single_task=TASK))
    rtot_record(cfg)
    return root


@pytest.fixture(scope="module")
def policy(pen_policy) -> Path:
    return pen_policy


def test_trigger_gated_demos_hold_only_the_operators_ticks(demos):
    ds = LeRobotDataset("local/demos", root=demos)
    meta = read_episode_meta(demos)
    assert ds.num_episodes == 3 and all(m["source"] == "teleop" for m in meta.values())
    assert all(m["context_frames"] == 0 for m in meta.values())
    # the expert lets go when the pen is in the box: the idle ticks after that are not in the episode
    assert all(30 < m["operator_frames"] < 100 for m in meta.values())
    assert ds.num_frames == sum(m["operator_frames"] for m in meta.values())
    assert bool(ds[0][INTERVENTION]) and not bool(ds[0][CONTEXT])
    assert not (demos / "images").exists()  # LeRobot's frame scratch folder, empty after encoding


@pytest.fixture(scope="module")
def takeovers(demos, policy) -> Path:
    root = demos.parent / "takeovers"
    cli("rtot-record", "--takeover=true", f"--policy.path={os.path.relpath(policy, demos.parent)}",
        "--teleop.type=rtot_sim_operator",
        "--context_s=2", "--round_name=a", f"--display_save={demos.parent / 'live.rrd'}",
        *sim_args(root, "local/takeovers", 2), cwd=demos.parent)
    return root


def test_takeovers_by_the_simulated_operator(takeovers, policy):
    root = takeovers
    assert (root.parent / "live.rrd").stat().st_size > 50_000  # live view: cameras per tick, actions, control
    ds = LeRobotDataset("local/takeovers", root=root)
    meta = read_episode_meta(root)
    assert ds.num_episodes >= 1 and len(meta) == ds.num_episodes
    cols = ds.hf_dataset.with_format("numpy")
    ep = np.asarray(cols["episode_index"])
    ctx = np.asarray(cols[CONTEXT]).reshape(-1)
    op = np.asarray(cols[INTERVENTION]).reshape(-1)
    action = np.asarray(cols["action"]).reshape(len(ep), -1)
    policy_action = np.asarray(cols[POLICY_ACTION]).reshape(len(ep), -1)
    for i, m in meta.items():
        rows = ep == i
        assert m["source"] == "takeover" and m["round"] == "a" and m["policy"] == str(policy)  # absolute
        assert m["rollout"] in (0, 1) and m["trial"]["seed"] == SPLITS["train"][0] + m["rollout"]  # its trial
        assert ctx[rows].sum() == m["context_frames"] <= 20 and op[rows].sum() == m["operator_frames"]
        first_op = np.flatnonzero(op[rows])[0]
        assert ctx[rows][:first_op].all() and not ctx[rows][first_op:].any()  # context first, then the operator
    np.testing.assert_array_equal(action[ctx], policy_action[ctx])
    assert (policy_action[op] == 0).all()
    assert nan_free(root) == []


def test_lerobot_doctor_finds_no_failure_in_our_datasets(demos, takeovers, tmp_path):
    """An outside judge (lerobot-doctor, a dev extra): no check fails; its warnings are judged in the README."""
    for root in (demos, takeovers):
        p = cli("lerobot-doctor", "check", str(root), "--json", cwd=tmp_path, ok=None)
        report = json.loads(p.stdout)
        failures = [f"{c['name']}: {m['message']}" for c in report["checks"] for m in c["messages"]
                    if m["severity"] == "FAIL"]
        assert report["overall_severity"] != "FAIL" and failures == [], failures


def test_takeover_dataset_plays_in_lerobot_dataset_viz(takeovers, tmp_path):
    cli("lerobot-dataset-viz", "--repo-id=local/takeovers", f"--root={takeovers}", "--episode-index=0", "--save=1",
        f"--output-dir={tmp_path}", "--num-workers=0", cwd=tmp_path)
    assert next(tmp_path.glob("*.rrd")).stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_recording_stopped_by_a_signal_keeps_every_saved_episode_and_says_so_in_one_line(sig, tmp_path):
    """`kill -TERM` and Ctrl-C mid-recording: the same clean stop, each saved episode kept, the dataset finalized."""
    root, log = tmp_path / "demos", tmp_path / "log"
    with log.open("w") as err:
        proc = subprocess.Popen([str(BIN / "rtot-record"), "--teleop.type=rtot_sim_expert", "--robot.camera_names=[]",
                                 *sim_args(root, "local/stopped", 2000)], cwd=tmp_path, env=ENV, stderr=err,
                                stdout=subprocess.DEVNULL)
        deadline = time.monotonic() + 300
        # three finished, most still queued; of 2000, so that on a busy machine the signal still lands mid-recording
        # (of 8, of 40 beside three busy processes, and of 400 beside three once the writer started in 0.1 s, the
        # recording had finished before it arrived; the signal ends it long before the 2000th)
        while "Recording episode 4 of 2000" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.2)
        proc.send_signal(sig)
        code = proc.wait(timeout=120)
    text = log.read_text()
    saved = int(re.findall(r"finalized: (\d+) episodes saved", text)[-1])
    assert code == 128 + sig and "Traceback" not in text, text[-3000:]
    assert text.strip().splitlines()[-1].endswith("what was saved is kept (the lines above say what)")
    assert 3 <= saved == len(re.findall(r"episode \d+ saved", text))  # what was queued was written, too
    assert LeRobotDataset("local/stopped", root=root).num_episodes == saved


def _takeover_args(policy: Path, root: Path) -> list[str]:
    return ["rtot-record", "--takeover=true", f"--policy.path={policy}", "--teleop.type=rtot_sim_operator",
            "--teleop.handback=progress", "--context_s=2", "--noise_seed=0", *sim_args(root, "local/resumed", 3)]


def _episodes(root: Path) -> list[tuple]:
    """What each takeover was: its rollout, trial, frames and start (its `episode_index` aside)."""
    return [(m["rollout"], m["trial"]["seed"], m["context_frames"], m["operator_frames"], m["takeover_start_s"],
             m["counts"]) for m in read_episode_meta(root).values()]


def _kill_once(args: list[str], root: Path, cwd: Path, when) -> None:
    """Run `args` (recording into `root`), `kill -9` it once its log satisfies `when`, and wait for its writer,
    left alone, to save what it was sent and finalize."""
    log = cwd / "log"
    with log.open("w") as err:
        proc = subprocess.Popen([str(BIN / args[0]), *args[1:]], cwd=cwd, env=ENV, stderr=err,
                                stdout=subprocess.DEVNULL)
        deadline = time.monotonic() + 300
        while not when(text := log.read_text()):
            assert proc.poll() is None and time.monotonic() < deadline, text[-3000:]
            time.sleep(0.05)
        proc.kill()
        assert proc.wait(timeout=60) == -signal.SIGKILL
    while interrupted(root):  # a finalized dataset keeps neither a commit record nor a spool
        assert time.monotonic() < deadline + 300, "the killed recorder's writer never finalized"
        time.sleep(0.2)


def _handed_back(root: Path, episode: int) -> bool:
    """Whether the writer has the takeover `episode`: sealed in its spool, or saved."""
    meta = root / "meta" / "rtot_episodes.jsonl"
    return ((root / SPOOL / f"{episode}.pkl").is_file()
            or (meta.is_file() and f'"episode_index": {episode},' in meta.read_text()))


def test_a_recording_killed_mid_rollout_goes_on_with_resume_as_if_never_stopped(policy, tmp_path):
    """`kill -9` right after a hand-back, then the same command with `--resume=true`: the rollouts before the
    last saved takeover's are kept, that rollout plays again from its start (its saved takeovers taken out, not
    kept twice), and the dataset is the uninterrupted run's, takeover for takeover, with the same counts."""
    whole = cli(*_takeover_args(policy, tmp_path / "whole"), cwd=tmp_path)
    first_of_second = next(i for i, e in enumerate(_episodes(tmp_path / "whole")) if e[0] == 1)
    root = tmp_path / "killed"
    # once the second rollout's first takeover is handed back, that rollout still running
    _kill_once(_takeover_args(policy, root), root, tmp_path, lambda text: _handed_back(root, first_of_second))
    rows = read_episode_meta(root)
    before, last = _episodes(root), rows[max(rows)]
    assert last["rollout"] == 1 and last["reason"] == "release"  # what came after its hand-back is not saved
    p = cli(*_takeover_args(policy, root), "--resume=true", cwd=tmp_path)
    text = p.stdout + p.stderr
    # that rollout plays again, with the ones after it; the episodes saved from it are taken out first
    assert re.findall(r"Recording rollout (\d+) of 3", text)[0] == "2"
    assert "plays again from its start" in text
    resumed = _episodes(root)
    assert resumed == _episodes(tmp_path / "whole") and resumed[:len(before)] == before
    finalized = r"finalized: (\d+) episodes saved now, (\d+) discarded"
    assert re.findall(finalized, text)[-1] == re.findall(finalized, whole.stdout + whole.stderr)[-1]
    assert LeRobotDataset("local/resumed", root=root).num_episodes == len(resumed) > 0


def test_rollouts_that_saved_nothing_are_not_played_again_by_a_resume(policy, tmp_path):
    """Rollouts without a takeover leave no episode to go on from (a round that asks rarely runs ten of them
    per takeover): `kill -9` in the third rollout of a recording whose operator never takes over, and the same
    command with `--resume=true` goes on at the third rollout, not the first."""
    root = tmp_path / "quiet"
    args = [*_takeover_args(policy, root), "--teleop.own_judgement=false"]
    _kill_once(args, root, tmp_path, lambda text: "Recording rollout 3 of 3" in text)
    p = cli(*args, "--resume=true", cwd=tmp_path)
    assert re.findall(r"Recording rollout (\d+) of 3", p.stderr) == ["3"], p.stderr[-3000:]
    assert "no takeover saved in 3 rollouts" in p.stderr


def test_takeover_without_a_policy_says_what_to_pass():
    with pytest.raises(ValueError, match=r"--policy\.path"):
        RtotRecordConfig(robot=RtotSimConfig(), teleop=SimExpertConfig(), takeover=True,
                         dataset=DatasetRecordConfig(repo_id="local/x"))
    with pytest.raises(ValueError, match=r"--release_ends_rollout.*--takeover=true"):
        RtotRecordConfig(robot=RtotSimConfig(), teleop=SimExpertConfig(), release_ends_rollout=True,
                         dataset=DatasetRecordConfig(repo_id="local/x"))


def test_a_policy_for_other_features_fails_before_the_robot_moves(policy, tmp_path):
    root = tmp_path / "never"
    p = cli("rtot-record", "--takeover=true", f"--policy.path={policy}", "--teleop.type=rtot_sim_operator",
            *sim_args(root, "local/never", 1, size=96), cwd=tmp_path, ok=False)
    assert "does not fit this robot" in p.stderr and "(64, 64)" in p.stderr
    assert not root.exists()  # nothing was created, nothing connected


def test_a_round_collects_merges_retrains_and_resumes(demos, policy, tmp_path):
    out = tmp_path / "round_a"
    tiny = Path(__file__).parents[1] / "configs" / "train" / "tiny.yaml"
    args = ["rtot-round", "--round_name=a", f"--policy.path={policy}", "--base_repo_id=local/demos",
            f"--base_root={demos}", "--num_takeovers=1", "--teleop.type=rtot_sim_operator", "--context_s=2",
            f"--train_config={tiny}", f"--output_dir={out}", *sim_args(tmp_path / "unused", "local/takeovers_a", 3)]
    cli(*args, cwd=tmp_path)
    lineage = json.loads((out / "lineage.json").read_text())
    assert list(lineage["done"]) == ["collect", "merge", "train"] and lineage["inputs"]["policy"] == str(policy)
    merged = LeRobotDataset("local/demos_it_a", root=out / "dataset")
    takeovers = lineage["done"]["collect"]["episodes"]
    assert takeovers == 1 and merged.num_episodes == 3 + takeovers
    meta = read_episode_meta(out / "dataset")
    assert [m["source"] for m in meta.values()] == ["teleop"] * 3 + ["takeover"]
    assert meta[3]["origin"]["repo_id"] == "local/takeovers_a" and meta[3]["round"] == "a"
    ckpt = Path(lineage["done"]["train"]["policy"])
    assert json.loads((ckpt / "rtot_lineage.json").read_text())["inputs"]["dataset"] == "local/demos"
    stamp = (out / "dataset" / "meta" / "info.json").stat().st_mtime_ns
    again = cli(*args, cwd=tmp_path)  # finished: nothing is redone
    assert (again.stdout + again.stderr).count("already done") == 3
    lineage["done"].pop("train")  # as if interrupted while training
    (out / "lineage.json").write_text(json.dumps(lineage))
    cli(*args, cwd=tmp_path)
    assert (out / "dataset" / "meta" / "info.json").stat().st_mtime_ns == stamp  # collection and merge kept
    assert "train" in json.loads((out / "lineage.json").read_text())["done"] and ckpt.exists()
    for step in ("train", "merge", "collect"):  # as if stopped while collecting: it goes on from what it saved
        lineage["done"].pop(step, None)
    (out / "lineage.json").write_text(json.dumps(lineage))
    resumed = cli(*args, cwd=tmp_path)
    assert "plays again from its start" in resumed.stderr or "Recording rollout" not in resumed.stderr
    assert json.loads((out / "lineage.json").read_text())["done"]["collect"]["episodes"] == 1
    other = cli(*[a.replace("--round_name=a", "--round_name=b") for a in args], cwd=tmp_path, ok=False)
    assert "other inputs" in other.stderr


def test_a_round_short_of_its_takeovers_goes_on_when_more_rollouts_are_allowed(demos, policy, tmp_path):
    """A collection that ran out of rollouts short of its takeovers is done as far as it went; the same round
    with more rollouts allowed goes on from what it collected and ends as the uninterrupted longer one."""
    out = tmp_path / "round_a"

    def round_args(rollouts: int, out: Path) -> list[str]:
        return ["rtot-round", "--round_name=a", f"--policy.path={policy}", "--base_repo_id=local/demos",
                f"--base_root={demos}", "--num_takeovers=50", "--teleop.type=rtot_sim_operator",
                "--teleop.handback=progress", "--context_s=2", "--noise_seed=0", "--train=false",
                f"--output_dir={out}", *sim_args(tmp_path / "unused", "local/takeovers_a", rollouts)]

    cli(*round_args(1, out), cwd=tmp_path)
    short = json.loads((out / "lineage.json").read_text())["done"]["collect"]
    assert short["rollouts"] == 1 and 0 < short["episodes"] < 50, short
    first = _episodes(out / "takeovers")
    more = cli(*round_args(3, out), cwd=tmp_path)
    assert "more rollouts are allowed now (3): the collection goes on" in more.stderr
    done = json.loads((out / "lineage.json").read_text())["done"]
    assert done["collect"]["rollouts"] == 3 and done["merge"]["episodes"] == 3 + done["collect"]["episodes"]
    # it goes on after the rollout it finished (the recorder noted it), not at its last saved takeover's, which
    # would play again
    assert re.findall(r"Recording rollout (\d+) of 3", more.stderr)[0] == "2" and "plays again" not in more.stderr
    cli(*round_args(3, tmp_path / "whole"), cwd=tmp_path)
    assert _episodes(out / "takeovers") == _episodes(tmp_path / "whole" / "takeovers")
    assert _episodes(out / "takeovers")[:len(first)] == first


def _one_line_error(p: subprocess.CompletedProcess, *says: str) -> None:
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr[-3000:]
    assert all(s in p.stderr for s in says), p.stderr[-3000:]


def test_a_teleop_that_cannot_connect_ends_the_run_and_leaves_nothing(tmp_path):
    import socket

    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))  # another program holds the bridge's port
    root = tmp_path / "never"
    try:
        args = [a for a in sim_args(root, "local/never", 1) if not a.startswith("--teleop.")]
        p = cli("rtot-record", "--teleop.type=rtot_network", f"--teleop.port={taken.getsockname()[1]}", *args,
                cwd=tmp_path, ok=False)
    finally:
        taken.close()
    _one_line_error(p, "NetworkBridge did not connect", "--teleop.* flags")
    assert not root.exists()


def test_bad_recording_flags_are_one_line_errors_that_create_nothing(tmp_path):
    root = tmp_path / "zero_fps"
    p = cli("rtot-record", "--teleop.type=rtot_sim_expert", *sim_args(root, "local/z", 1), "--dataset.fps=0",
            cwd=tmp_path, ok=False)
    _one_line_error(p, "--dataset.fps=0")
    assert not root.exists()
    taken = tmp_path / "taken"
    (taken / "meta").mkdir(parents=True)
    p = cli("rtot-record", "--teleop.type=rtot_sim_expert", *sim_args(taken, "local/t", 1), cwd=tmp_path, ok=False)
    _one_line_error(p, f"{taken} already exists", "--dataset.root")
