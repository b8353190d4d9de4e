"""A new trial for each episode of stock `lerobot-record`, when it announces one.

LeRobot's record loop gives a robot no episode boundary: it tells the person at the robot instead, through
`log_say` (a log line and, with `--play_sounds`, speech): "Recording episode N" as each episode starts (N again
for a re-recorded one), "Reset the environment" between them. A person resets a real scene; the simulated robot
listens to the same announcement on the log and starts the next trial, or the same trial again for a
re-recorded episode. rtot-record starts its trials itself and announces nothing this listens to.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable

EPISODE = re.compile(r"Recording episode (\d+)")  # lerobot-record 0.6.1's words


class EpisodeCues(logging.Handler):
    """On the root logger while the robot is connected: `start(same_trial)` at every announced episode start but
    the first (the trial the robot connected with)."""

    def __init__(self, start: Callable[[bool], None]) -> None:
        super().__init__(logging.INFO)
        self.start, self.episode = start, None  # the episode announced last

    def emit(self, record: logging.LogRecord) -> None:
        match = EPISODE.fullmatch(record.getMessage()) if record.funcName == "log_say" else None
        if match is None:
            return
        episode = int(match.group(1))
        if self.episode is not None:
            self.start(episode == self.episode)  # the same number again: that episode is re-recorded
        self.episode = episode
