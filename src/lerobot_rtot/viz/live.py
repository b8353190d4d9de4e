"""Rerun live view of a record / takeover session: cameras, commanded action, who is in control (a timeline
of takeovers), the context-buffer fill, and the OOD distance once a detector provides it.

`save_to` writes an .rrd file instead of streaming to a viewer (headless machines, tests, sharing a run).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr


class LiveView:
    def __init__(self, action_names: list[str], session: str = "rtot_takeover", save_to: Path | None = None,
                 ip: str | None = None, port: int | None = None) -> None:
        self.action_names = action_names
        rr.init(session, spawn=False)
        if save_to is not None:
            rr.save(str(save_to))
        elif ip is not None:
            rr.connect_grpc(f"rerun+http://{ip}:{port or 9876}/proxy")
        else:
            rr.spawn(memory_limit="10%")
        self._last, self._alert = None, False

    def log_tick(self, info: dict[str, Any]) -> None:
        """The `on_tick` callback of the takeover loop."""
        rr.set_time("tick", sequence=info["tick"])
        rr.set_time("time", duration=info["t"])
        for key, value in info["observation"].items():
            if isinstance(value, np.ndarray) and value.ndim == 3:
                rr.log(f"cameras/{key}", rr.Image(value))
        for name, value in zip(self.action_names, info["action"], strict=True):
            rr.log(f"action/{name}", rr.Scalars(float(value)))
        operator = info["controller"] == "operator"
        rr.log("takeover/operator_in_control", rr.Scalars(1.0 if operator else 0.0))
        rr.log("takeover/context_buffer_fill", rr.Scalars(float(info["buffer_fill"])))
        ood = info.get("ood_distance", math.nan)
        if math.isfinite(ood):
            rr.log("takeover/ood_distance", rr.Scalars(float(ood)))
            if math.isfinite(threshold := info.get("ood_threshold", math.nan)):
                rr.log("takeover/ood_threshold", rr.Scalars(float(threshold)))
        alert = bool(info.get("ood_alert", False))
        if alert and not self._alert:
            rr.log("takeover/events", rr.TextLog(f"OOD alert at {info['t']:.1f} s: distance {ood:.1f}",
                                                 level=rr.TextLogLevel.WARN))
        self._alert = alert
        if info["controller"] != self._last:
            rr.log("takeover/events", rr.TextLog(f"{info['controller']} in control at {info['t']:.1f} s"))
            self._last = info["controller"]

    def close(self) -> None:
        rr.disconnect()
