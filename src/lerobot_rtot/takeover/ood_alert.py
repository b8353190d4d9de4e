"""An alarm on the live OOD distance, beyond the paper: when the policy's observation leaves what it was
trained on (distance over the detector's calibrated threshold), tell the operator at once — a warning, a sound
(`alert_sound.py`), a marker in the rerun view — and, if asked, request a takeover from a teleop that can take
one by itself (the simulated operator)."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from .alert_sound import AlertSound

logger = logging.getLogger(__name__)


class OodAlert:
    def __init__(self, threshold: float, request_takeover: Callable[[str], None] | None = None,
                 sound: AlertSound | None = None, meaning: str = "the policy is off its training data") -> None:
        if not math.isfinite(threshold):
            logger.warning("the OOD detector has no finite threshold (calibrate it on more held-out frames): no alerts")
        self.threshold, self.request_takeover, self.sound = threshold, request_takeover, sound or AlertSound()
        self.meaning = meaning  # what a crossing says (the detector's `alarm`)
        self.active, self.count = False, 0

    def update(self, distance: float, t: float) -> bool:
        """True while the distance is over the threshold; acts on the tick it crosses."""
        over = math.isfinite(distance) and distance > self.threshold
        if over and not self.active:
            self.count += 1
            # %.3g: a Mahalanobis distance reads in tens, a denoising loss in hundredths
            logger.warning("OOD: score %.3g over %.3g at %.1f s — %s", distance, self.threshold, t, self.meaning)
            self.sound.play()
            if self.request_takeover is not None:
                self.request_takeover(f"ood score {distance:.3g}")
        self.active = over
        return over

    def reset(self) -> None:
        """The operator took over: if the policy is still off its data when it gets control back, say so again."""
        self.active = False
