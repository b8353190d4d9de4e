"""Rice scooping (granular), as the package knows it without loading its scene (`rice_scoop.py`)."""

from ..facts import GRAMS, TaskFacts

# the paper ran rice with the end-effector camera alone
FACTS = TaskFacts("rice_scoop", "Scoop rice from the full bowl into the empty bowl.", "RiceScoop-v0", GRAMS, paper={
    "ee_cam": {"π_I^20": (4.0, 4.0), "π_I^40": (19.8, 12.9), "π_IT^a": (35.4, 11.0), "π_I^60": (41.0, 13.5),
               "π_IT^b": (49.2, 9.4)}},
    entry_point=f"{__name__}.rice_scoop:RiceScoop")
