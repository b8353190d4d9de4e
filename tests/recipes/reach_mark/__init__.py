"""CONTRIBUTING.md's task recipe done once: a fourth task as one folder (tests/test_recipes.py adds it)."""

from lerobot_rtot.sim.tasks.facts import SUCCESS, TaskFacts

FACTS = TaskFacts("reach_mark", "Move the gripper over the red mark.", "ReachMark-v0", SUCCESS, paper={},
                  entry_point=f"{__name__}.reach_mark:ReachMark")
