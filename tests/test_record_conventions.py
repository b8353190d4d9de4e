"""rtot-record's LeRobot conventions that need no robot: speaking as lerobot-record does, pushing to the Hub."""

import logging
import time

import pytest
from lerobot.configs.dataset import DatasetRecordConfig

from lerobot_rtot.recording.record import Recorded, push_to_hub
from lerobot_rtot.takeover.alert_sound import announcer
from stand_ins import command_on_path
from synthetic import make


def test_announcements_are_spoken_by_the_machines_speech_command(tmp_path, monkeypatch):
    heard = command_on_path(tmp_path, monkeypatch, "spd-say")
    announcer(True)("Recording episode 1 of 3")
    deadline = time.monotonic() + 10
    while not heard.exists() and time.monotonic() < deadline:  # spoken without blocking the caller
        time.sleep(0.01)
    assert heard.read_text().strip() == "Recording episode 1 of 3"


def test_no_speech_command_warns_once_and_logs_the_text(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("PATH", str(tmp_path))
    with caplog.at_level(logging.INFO):
        say = announcer(True)
        say("Recording rollout 1 of 2")
        say("Recording rollout 2 of 2")
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "spd-say" in warnings[0].getMessage()
    assert [r.getMessage() for r in caplog.records if r.levelno == logging.INFO][-2:] == [
        "Recording rollout 1 of 2", "Recording rollout 2 of 2"]


def test_a_push_that_fails_names_the_saved_dataset_and_leaves_it_intact(tmp_path):
    """Offline (as every test runs), the Hub refuses: the error says where the data is and how to push later."""
    ref = make(tmp_path / "d", 1, [4, 5], camera=False)
    with pytest.raises(RuntimeError, match=f"saved in {ref.path}.*--dataset.push_to_hub=false"):
        push_to_hub(Recorded(ref.repo_id, ref.path, 2, 9), DatasetRecordConfig(repo_id=ref.repo_id))
    assert ref.load().num_episodes == 2
