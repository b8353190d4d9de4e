"""The OOD alert's sound: the operator's eyes are on the robot, not the screen.

`tone` plays a short two-note chime through the first audio player on PATH (PulseAudio's `paplay`, ALSA's
`aplay`, macOS's `afplay`) in a background thread, so the control tick never waits for audio; without a
player it falls back to the terminal bell. `bell` is the terminal bell only; `off` is silence.
"""

from __future__ import annotations

import functools
import logging
import platform
import shutil
import subprocess
import sys
import threading
import wave
from collections.abc import Callable
from pathlib import Path

import numpy as np
from lerobot.utils.utils import log_say

from .. import scratch
from ..choices import check_choice

logger = logging.getLogger(__name__)
SOUNDS = ("tone", "bell", "off")
PLAYERS = (("paplay",), ("aplay", "-q"), ("afplay",))
RATE = 22_050


def chime(path: Path, notes: tuple[float, ...] = (880.0, 1320.0), note_s: float = 0.12) -> Path:
    """A mono 16-bit WAV of `notes`, each faded in and out so it does not click."""
    t = np.arange(int(RATE * note_s)) / RATE
    fade = np.minimum(1.0, np.minimum(t, note_s - t) / 0.01)
    pcm = np.concatenate([0.4 * np.sin(2 * np.pi * f * t) * fade for f in notes])
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes((pcm * 32767).astype("<i2").tobytes())
    return path


def announcer(play_sounds: bool) -> Callable[[str], None]:
    """LeRobot's `log_say` (`--play_sounds`, as `lerobot-record` speaks), text only where the machine has no
    speech command: one warning instead of one per announcement."""
    command = {"Linux": "spd-say", "Darwin": "say", "Windows": "PowerShell"}.get(platform.system())
    if play_sounds and (command is None or shutil.which(command) is None):
        logger.warning("--play_sounds: no %s on PATH; announcements are logged only", command or "speech command")
        play_sounds = False
    return functools.partial(log_say, play_sounds=play_sounds)


class AlertSound:
    def __init__(self, mode: str = "bell") -> None:
        check_choice("--ood_sound", mode, SOUNDS)
        self.mode, self.command, self.playing = mode, None, None
        if mode == "tone":
            player = next((p for p in PLAYERS if shutil.which(p[0])), None)
            if player is None:
                logger.warning("--ood_sound=tone: no audio player on PATH (%s); using the terminal bell",
                               ", ".join(p[0] for p in PLAYERS))
                self.mode = "bell"
            else:
                folder = scratch.fresh(None, "rtot-alert-")  # swept by the next run once this one ends
                folder.mkdir()
                self.wav = chime(folder / "alert.wav")
                self.command = [shutil.which(player[0]), *player[1:], str(self.wav)]

    def play(self) -> None:
        """Start the sound and return at once (`playing`: the thread playing a tone)."""
        if self.mode == "bell" and sys.stderr.isatty():
            sys.stderr.write("\a")
        if self.command is not None:
            self.playing = threading.Thread(target=subprocess.run, args=(self.command,), daemon=True,
                                            kwargs={"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL})
            self.playing.start()
