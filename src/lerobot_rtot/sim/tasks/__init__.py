"""The tasks, one folder each (`catalog.py` finds them). Names here load on first use, so that reading a task's
facts loads no scene."""

from ...lazy import exports

_WHERE = {"TASKS": "..catalog", "make_task": "..catalog", "Expert": ".base", "Task": ".base", "TaskScore": ".base",
          "TrialConfig": ".base"}
__all__ = sorted(_WHERE)
__getattr__ = exports(__name__, _WHERE)
