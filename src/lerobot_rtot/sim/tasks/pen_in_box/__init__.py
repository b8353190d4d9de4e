"""Pen-in-box (rigid), as the package knows it without loading its scene (`pen_in_box.py`)."""

from ..facts import SUCCESS, TaskFacts, percent

FACTS = TaskFacts("pen_in_box", "Put the pen into the box.", "PenInBox-v0", SUCCESS, paper={
    "ee_cam": percent({"π_I^20": 30, "π_I^40": 60, "π_IT^a": 100, "π_I^60": 60, "π_IT^b": 90}),
    "scene_cam": percent({"π_I^20": 40, "π_I^40": 40, "π_IT^a": 90, "π_I^60": 70, "π_IT^b": 100})},
    entry_point=f"{__name__}.pen_in_box:PenInBox")
