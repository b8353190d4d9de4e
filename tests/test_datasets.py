"""Subset, merge, local hub and info on real LeRobotDatasets: frame-exact content, origins, refusals."""

import importlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from lerobot.datasets import LeRobotDataset

from lerobot_rtot import scratch
from lerobot_rtot.datasets import DatasetRef, dataset_info, merge, push_local, subset
from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.schema import CONTEXT, INTERVENTION, OOD_MEASURED, POLICY_ACTION, rtot_frame
from synthetic import CAM, columns, make, nan_free


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    base = tmp_path_factory.mktemp("ds")
    return base, [make(base / "initial", 1, [4, 5, 3]), make(base / "takeovers", 2, [6, 4], context=2,
                                                               source="takeover"),
                  make(base / "plain", 3, [3, 3], rtot=False)]


def test_merge_keeps_every_frame_once_with_its_origin(sources):
    base, srcs = sources
    out = merge(srcs, DatasetRef("local/merged", base / "merged"))
    m = columns(out)
    state = m["observation.state"].astype(int)
    expected = [(t, e, i) for t, lengths in ((1, [4, 5, 3]), (2, [6, 4]), (3, [3, 3]))
                for e, n in enumerate(lengths) for i in range(n)]
    assert [tuple(s) for s in state] == expected  # every source frame once, in order
    np.testing.assert_array_equal(m["action"][:, 0], 10 * state[:, 0] + state[:, 2])  # columns stay aligned
    assert np.array_equal(np.unique(m["episode_index"]), np.arange(7))
    # RTOT columns: the plain dataset got operator frames with no policy action; context frames kept
    assert m[CONTEXT].sum() == 4 and (state[m[CONTEXT][:, 0], 2] < 2).all()
    plain = state[:, 0] == 3
    assert m[INTERVENTION][plain].all() and (m[POLICY_ACTION][plain] == 0).all() and not m[OOD_MEASURED][plain].any()
    meta = read_episode_meta(out.path)
    assert [meta[e]["origin"]["repo_id"] for e in range(7)] == ["local/d1"] * 3 + ["local/d2"] * 2 + ["local/d3"] * 2
    assert [meta[e]["origin"]["episode_index"] for e in range(7)] == [0, 1, 2, 0, 1, 0, 1]
    assert meta[3]["source"] == "takeover" and meta[3]["round"] == "a"
    # videos decode to the right frame: merged frame k shows its source frame's number
    ds = out.load()
    for k in (0, 13, len(state) - 1):
        t, _, i = state[k]
        assert abs(float(ds[k][CAM].mean()) * 255 - (40 * t + 8 * i) % 256) < 6
    info = {r.source: r for r in dataset_info(out)}
    assert info["all"].episodes == 7 and info["all"].takeovers == 2 and info["all"].context_frames == 4
    assert info["local/d2 [takeover, round a]"].seconds == pytest.approx(1.0)
    assert not list(base.glob(".*"))  # no scratch or partial folders left
    assert nan_free(out.path) == []  # every JSON parser and stock tool reads it


def test_a_merge_of_merges_of_resumed_recordings_loads(tmp_path):
    """A recording that resumed keeps several metadata files (rtot-record saves each episode so); LeRobot's
    aggregate packs their rows into one file but kept the old file numbers, and merging the result again
    looked for files that do not exist (round b of every experiment)."""
    resumed = make(tmp_path / "resumed", 5, [4, 3], context=2, source="takeover", camera=False)
    ds = LeRobotDataset.resume(resumed.repo_id, root=resumed.path)
    for i in range(5):
        ds.add_frame({"observation.state": np.array([5, 2, i], np.float32), "action": np.full(1, 50 + i, np.float32),
                      "task": "t", **rtot_frame(1, intervention=True)})
    ds.save_episode()
    ds.finalize()
    assert len(list(resumed.path.glob("meta/episodes/*/*.parquet"))) == 2
    plain = [make(tmp_path / f"p{t}", t, [3, 4], camera=False) for t in (6, 7)]
    first = merge([plain[0], resumed], DatasetRef("local/m1", tmp_path / "m1"))
    second = merge([first, plain[1]], DatasetRef("local/m2", tmp_path / "m2"))
    m = columns(second)
    assert m["episode_index"].max() == 6 and [tuple(s) for s in m["observation.state"][-4:].astype(int)] == [
        (7, 1, i) for i in range(4)]
    rows = pq.read_table(next((tmp_path / "m1").glob("meta/episodes/*/*.parquet"))).to_pydict()
    assert set(rows["meta/episodes/file_index"]) == {0}


def test_a_lerobot_dagger_dataset_merges_with_its_policy_frames_as_context(sources):
    """LeRobot's DAgger marks the policy's frames `intervention` false: they become the context of the
    correction that follows (no action target under --context=mask), and each episode counts as a takeover."""
    base, srcs = sources
    dagger = make(base / "dagger", 4, [5, 4], rtot=False, dagger=2)
    m = columns(merge([srcs[0], dagger], DatasetRef("local/with_dagger", base / "with_dagger")))
    ours = m["observation.state"][:, 0] == 4
    policy_frames = m["observation.state"][:, 2] < 2
    np.testing.assert_array_equal(m[CONTEXT][ours, 0], policy_frames[ours])
    np.testing.assert_array_equal(m[INTERVENTION][ours, 0], ~policy_frames[ours])
    np.testing.assert_array_equal(m[POLICY_ACTION][ours & policy_frames], m["action"][ours & policy_frames])
    assert (m[POLICY_ACTION][ours & ~policy_frames] == 0).all() and not m[CONTEXT][~ours].any()
    info = {r.source: r for r in dataset_info(DatasetRef("local/with_dagger", base / "with_dagger"))}
    assert info["local/d4 [unknown]"].takeovers == 2 and info["local/d4 [unknown]"].context_frames == 4
    raw = {r.source: r for r in dataset_info(dagger)}  # the DAgger dataset as LeRobot wrote it
    assert raw["all"].takeovers == 2 and raw["all"].context_frames == 4


def test_subsets_of_first_n_and_a_list(sources):
    base, srcs = sources
    first = columns(subset(srcs[0], DatasetRef("local/first2", base / "first2"), first=2))
    assert [tuple(s) for s in first["observation.state"].astype(int)] == [(1, 0, i) for i in range(4)] + [
        (1, 1, i) for i in range(5)]
    picked = subset(srcs[1], DatasetRef("local/picked", base / "picked"), episodes=[1])
    cols = columns(picked)
    assert cols["n"] == 4 and (cols["observation.state"][:, 1] == 1).all() and (cols["episode_index"] == 0).all()
    assert read_episode_meta(picked.path)[0]["source"] == "takeover"
    with pytest.raises(ValueError, match=r"episodes 0\.\.2"):
        subset(srcs[0], DatasetRef("local/x", base / "x"), first=4)
    assert not (base / "x").exists()


def test_bad_merges_are_refused_before_anything_is_written(sources, tmp_path):
    _, srcs = sources
    other_fps = make(tmp_path / "fps", 4, [3], fps=30)
    other_actions = make(tmp_path / "act", 5, [3], action_names=("x.vel", "y.vel"))
    for bad, what in ((other_fps, "fps differ"), (other_actions, "action and state spaces differ")):
        with pytest.raises(ValueError, match=what):
            merge([srcs[0], bad], DatasetRef("local/bad", tmp_path / "bad"))
        assert not (tmp_path / "bad").exists()
    with pytest.raises(FileExistsError, match="overwrite"):
        merge(srcs[:2], DatasetRef("local/d1", srcs[0].path))


def test_a_merge_over_an_old_destination_killed_while_deleting_it_leaves_the_new_one_whole(sources, tmp_path,
                                                                                            monkeypatch):
    _, srcs = sources
    dst = DatasetRef("local/over", tmp_path / "over")
    merge(srcs[:2], dst)  # 5 episodes, replaced by 7
    real = scratch.shutil.rmtree

    def killed_midway(path, *args, **kwargs):  # the kill lands in the delete of the old dataset, wherever it is
        info = Path(path) / "meta" / "info.json"
        if info.exists() and json.loads(info.read_text())["total_episodes"] == 5:
            next(Path(path).rglob("*.parquet")).unlink()
            raise KeyboardInterrupt
        return real(path, *args, **kwargs)

    monkeypatch.setattr(scratch.shutil, "rmtree", killed_midway)
    with pytest.raises(KeyboardInterrupt):
        merge(srcs, dst, overwrite=True)
    monkeypatch.undo()
    assert LeRobotDataset(dst.repo_id, root=dst.path).num_episodes == 7


def test_an_interrupted_merge_leaves_nothing_at_the_destination(sources, tmp_path, monkeypatch):
    _, srcs = sources
    merge_module = importlib.import_module("lerobot_rtot.datasets.merge")  # the package exports merge()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(merge_module, "write_episode_meta", interrupted)  # the very last step of a merge
    with pytest.raises(KeyboardInterrupt):
        merge(srcs[:2], DatasetRef("local/m", tmp_path / "m"))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_merge_killed_midway_leaves_scratch_the_next_merge_removes(sources, tmp_path):
    """kill -9 skips every cleanup: the partial destination and scratch copies stay, until the next merge
    beside them sees their process gone."""
    _, srcs = sources
    code = ("import sys; from lerobot_rtot.datasets import DatasetRef, merge; "
            "merge([DatasetRef(*a.split('=')) for a in sys.argv[2:]], DatasetRef('local/k', sys.argv[1]))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "k"),
                             *(f"{s.repo_id}={s.path}" for s in (srcs[0], srcs[2]))],
                            env={**os.environ, "HF_HUB_OFFLINE": "1"})
    while not list(tmp_path.glob(".k.partial-*")) and proc.poll() is None:  # aggregating, after the scratch copy
        time.sleep(0.005)
    proc.kill()
    assert proc.wait() != 0, "the merge ended before it could be killed"
    assert {p.name.split("-")[0] for p in tmp_path.iterdir()} == {".k.partial", ".k.scratch"}
    merged = merge([srcs[0], srcs[2]], DatasetRef("local/k", tmp_path / "k"))
    assert merged.load().num_episodes == 5
    assert [p.name for p in tmp_path.iterdir()] == ["k"]


def test_sweep_removes_the_folders_of_dead_processes_only(tmp_path):
    dead = subprocess.Popen(["sleep", "60"])
    dead.kill()
    dead.wait()
    theirs, mine = tmp_path / f".x.partial-{dead.pid}-ab", tmp_path / f".x.partial-{os.getpid()}-cd"
    for d in (theirs, mine, tmp_path / ".x.partial-notapid-ef"):
        d.mkdir()
    assert scratch.sweep(tmp_path, ".x.partial-") == [theirs]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([mine.name, ".x.partial-notapid-ef"])


@pytest.mark.slow
def test_stock_lerobot_edit_dataset_merges_rtot_datasets_into_one_that_loads(sources, tmp_path):
    """No NaN in our columns, so LeRobot's pandas copy writes no nulls (they made every item fail to load)."""
    _, srcs = sources
    subprocess.run([str(Path(sys.executable).parent / "lerobot-edit-dataset"), "--operation.type=merge",
                    f"--operation.repo_ids=[{srcs[0].repo_id}, {srcs[1].repo_id}]",
                    f"--operation.roots=[{srcs[0].path}, {srcs[1].path}]", "--new_repo_id=local/stock",
                    f"--new_root={tmp_path / 'stock'}"], env={**os.environ, "HF_HUB_OFFLINE": "1"}, check=True,
                   capture_output=True)
    ds = LeRobotDataset("local/stock", root=tmp_path / "stock")
    assert ds.num_episodes == 5 and all(CONTEXT in ds[k] for k in range(ds.num_frames))
    assert nan_free(tmp_path / "stock") == []


@pytest.mark.slow
def test_push_to_a_local_hub_and_load_from_it(sources, tmp_path):
    _, srcs = sources
    pushed = push_local(srcs[1], str(tmp_path / "hub"), repo_id="me/takeovers_a")
    assert pushed.path == tmp_path / "hub" / "me" / "takeovers_a"
    assert LeRobotDataset("me/takeovers_a", root=pushed.path).num_episodes == 2
    env = {**os.environ, "HF_LEROBOT_HOME": str(tmp_path / "hub"), "HF_HUB_OFFLINE": "1"}
    code = "from lerobot.datasets import LeRobotDataset; print(LeRobotDataset('me/takeovers_a').num_frames)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split()[-1] == "10"
    with pytest.raises(FileExistsError):
        push_local(srcs[1], str(tmp_path / "hub"), repo_id="me/takeovers_a")


@pytest.mark.slow
def test_cli_merges_and_summarizes(sources, tmp_path):
    _, srcs = sources
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    cli = [str(Path(sys.executable).parent / "rtot-dataset")]
    subprocess.run([*cli, "--operation.type=merge", f"--operation.repo_ids=[{srcs[0].repo_id}, {srcs[1].repo_id}]",
                    f"--operation.roots=[{srcs[0].path}, {srcs[1].path}]", "--new_repo_id=local/cli",
                    f"--new_root={tmp_path / 'cli'}"], env=env, check=True, capture_output=True)
    out = subprocess.run([*cli, "--repo_id=local/cli", f"--root={tmp_path / 'cli'}", "--operation.type=info"],
                         env=env, check=True, capture_output=True, text=True)
    table = (out.stdout + out.stderr).splitlines()
    row = next(line for line in table if "local/d2 [takeover, round a]" in line).split()
    assert row[-5:] == ["2", "1.0", "0.50", "2", "40.0%"]  # episodes, s, mean s, takeovers, context share
    bad = subprocess.run([*cli, "--operation.type=merge", "--operation.repo_ids=[a]", "--new_repo_id=local/x"],
                         env=env, capture_output=True, text=True)
    assert bad.returncode != 0 and "at least two" in bad.stderr
