"""Where a stopped recording goes on (`recording.resume`), read from the episodes' own metadata."""

import numpy as np
import pytest

from lerobot_rtot.datasets.commit import commit, needs_repair
from lerobot_rtot.datasets.spool import EpisodeSpool
from lerobot_rtot.episode_meta import read_episode_meta, write_episode_meta
from lerobot_rtot.recording.resume import note_rollouts, resume_point
from lerobot_rtot.schema import rtot_frame
from lerobot_rtot.takeover.recorder import RecorderStats, SavedEpisode
from synthetic import make


def counts(discarded: int, policy_frames: int) -> dict[str, int]:
    return {"discarded": discarded, "policy_frames": policy_frames}


@pytest.fixture
def stopped(tmp_path):
    """Three takeovers: one from rollout 0, then two from rollout 1, the last ended by a hand-back."""
    ref = make(tmp_path / "ds", 1, [4, 5, 6], context=2, camera=False)
    rows = [dict(rollout=0, reason="release", rollout_counts=counts(0, 0), counts=counts(1, 30)),
            dict(rollout=1, reason="release", rollout_counts=counts(2, 150), counts=counts(2, 170)),
            dict(rollout=1, reason="release", rollout_counts=counts(2, 150), counts=counts(3, 190))]
    write_episode_meta(ref.path, [{"episode_index": i, "context_frames": 2, "operator_frames": n - 2,
                                   "takeover_start_s": 1.0, "takeover_stop_s": 2.0, **r}
                                  for i, (r, n) in enumerate(zip(rows, [4, 5, 6], strict=True))])
    return ref


def test_a_simulated_rollout_cut_after_a_hand_back_plays_again_without_its_takeovers(stopped):
    start = resume_point(stopped, replays=True)
    assert (start.rollout, start.keep) == (1, [0])
    assert (start.stats.saved, start.stats.discarded, start.stats.policy_frames) == (1, 2, 150)  # as it began
    start.apply(stopped)
    assert stopped.info().total_episodes == 1 and list(read_episode_meta(stopped.path)) == [0]


def test_with_a_person_every_takeover_stays_and_the_recording_goes_on_after_its_rollout(stopped):
    start = resume_point(stopped, replays=False)
    assert (start.rollout, start.keep, start.stats.discarded, start.stats.policy_frames) == (2, [0, 1, 2], 3, 190)
    assert sum(e.operator_frames for e in start.stats.kept) == 2 + 3 + 4
    start.apply(stopped)
    assert stopped.info().total_episodes == 3


def test_a_rollout_its_last_takeover_ended_is_not_played_again(stopped):
    rows = list(read_episode_meta(stopped.path).values())
    rows[-1]["reason"] = "time_limit"
    write_episode_meta(stopped.path, rows)
    start = resume_point(stopped, replays=True)
    assert (start.rollout, start.keep, start.stats.policy_frames) == (2, [0, 1, 2], 190)


def test_only_the_takeover_of_the_first_rollout_cut_leaves_no_dataset_behind(stopped):
    rows = [{**r, "rollout": 0} for r in read_episode_meta(stopped.path).values()]
    write_episode_meta(stopped.path, rows)
    start = resume_point(stopped, replays=True)
    assert (start.rollout, start.keep) == (0, [])
    start.apply(stopped)
    assert not stopped.path.exists()  # the recording starts it anew: LeRobot cannot go on with an empty dataset


def finished(rollouts: int, episodes: int, discarded: int, policy_frames: int) -> tuple:
    """What the recorder notes at a rollout's end: `episodes` handed to the writer by then."""
    kept = [SavedEpisode(i, 2, 2, 1.0, 2.0) for i in range(episodes)]
    return rollouts, RecorderStats(kept=kept, discarded=discarded, policy_frames=policy_frames)


def test_rollouts_finished_after_the_last_takeover_are_not_played_again(stopped):
    note_rollouts(stopped.path, *finished(5, 3, 3, 600))  # rollout 1 went on after its hand-back, then 2-4
    start = resume_point(stopped, replays=True)
    assert (start.rollout, start.keep, start.stats.discarded, start.stats.policy_frames) == (5, [0, 1, 2], 3, 600)
    assert start.trial is None and start.stats.saved == 3


def test_a_note_counting_episodes_the_writer_never_saved_is_not_trusted(stopped):
    note_rollouts(stopped.path, *finished(5, 4, 3, 600))  # a fourth takeover was handed over, then lost
    assert resume_point(stopped, replays=True).rollout == 1  # the last saved one's rollout plays again


def test_the_rollouts_note_is_kept_by_a_repair(stopped):
    commit(stopped.path)
    note_rollouts(stopped.path, *finished(5, 3, 3, 600))  # rewritten after the commit: not the writer's file
    (stopped.path / "data" / "chunk-000" / "file-999.parquet").write_bytes(b"PAR1 half")
    assert resume_point(stopped, replays=True).rollout == 5


@pytest.mark.parametrize("damage, says", [
    (lambda rows: rows[:-1], "RTOT facts for 2"),
    (lambda rows: [{k: v for k, v in r.items() if k != "counts"} for r in rows], "start a new dataset"),
])
def test_a_dataset_that_cannot_say_where_it_stopped_is_refused_with_the_fix(stopped, damage, says):
    write_episode_meta(stopped.path, damage(list(read_episode_meta(stopped.path).values())))
    with pytest.raises(ValueError, match=says):
        resume_point(stopped, replays=False)


def test_a_recording_whose_writer_was_killed_is_repaired_before_it_goes_on(stopped):
    commit(stopped.path)  # the writer's record after its last save, then a half-written file it left
    torn = stopped.path / "data" / "chunk-000" / "file-999.parquet"
    torn.write_bytes(b"PAR1 half")
    start = resume_point(stopped, replays=True)
    assert not torn.exists() and not needs_repair(stopped.path) and start.rollout == 1


def spooled_takeover(spool: EpisodeSpool, e: int, frames: int) -> None:
    """What the writer spools of a takeover it was handed: episode `e`'s frames (as `synthetic.make` writes
    them: state (tag 1, episode, frame)), then its facts as the recorder sends them."""
    for i in range(frames):
        spool.add({"observation.state": np.array([1, e, i], np.float32), "task": "t",
                   "action": np.full(1, 10 + i, np.float32), **rtot_frame(1, intervention=True)})
    spool.seal({"episode_index": e, "rollout": 2, "reason": "release", "context_frames": 0, "operator_frames": frames,
                "takeover_start_s": 1.0, "takeover_stop_s": 2.0, "counts": counts(3, 250)})


def test_takeovers_a_killed_writer_had_spooled_but_not_saved_are_saved_by_the_resume(stopped):
    """A writer killed with a backlog: after its last durable save (the commit) it was handed two more takeovers
    (spooled, then half-saved into new files) and was receiving a third; the resume keeps both handed back,
    in order, drops the one in flight, and goes on after the rollouts the recorder noted as finished."""
    commit(stopped.path)
    spool = EpisodeSpool(stopped.path)
    spooled_takeover(spool, 3, 4)
    spooled_takeover(spool, 4, 3)
    spool.add({"observation.state": np.array([1, 5, 0], np.float32)})  # in flight: never handed back
    (stopped.path / "data" / "chunk-000" / "file-999.parquet").write_bytes(b"PAR1 half")
    note_rollouts(stopped.path, *finished(3, 5, 3, 250))
    start = resume_point(stopped, replays=True)
    assert (start.rollout, start.keep, start.stats.discarded) == (3, [0, 1, 2, 3, 4], 3)
    ds = stopped.load()
    state = np.asarray(ds.hf_dataset.with_format("numpy")["observation.state"]).astype(int)
    assert [tuple(s) for s in state[-7:]] == [(1, 3, i) for i in range(4)] + [(1, 4, i) for i in range(3)]
    assert read_episode_meta(stopped.path)[4]["operator_frames"] == 3
    assert not (stopped.path / "meta" / "rtot_spool").exists() and not needs_repair(stopped.path)
