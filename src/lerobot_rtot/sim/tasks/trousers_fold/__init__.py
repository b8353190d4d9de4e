"""Trousers folding (deformable), as the package knows it without loading its scene (`trousers_fold.py`)."""

from ..facts import SUCCESS, TaskFacts, percent

FACTS = TaskFacts("trousers_fold", "Fold both trouser legs over the waist.", "TrousersFold-v0", SUCCESS, paper={
    "ee_cam": percent({"π_I^20": 30, "π_I^40": 57.5, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 82.5}),
    "scene_cam": percent({"π_I^20": 30, "π_I^40": 45, "π_IT^a": 70, "π_I^60": 70, "π_IT^b": 80})},
    entry_point=f"{__name__}.trousers_fold:TrousersFold")
