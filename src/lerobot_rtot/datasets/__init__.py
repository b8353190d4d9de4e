"""Dataset tools for the RTOT cycle: subsets, merges that keep each episode's origin, a local hub, summaries."""

from .info import dataset_info
from .local_hub import push_local
from .merge import merge
from .staging import DatasetRef
from .subset import subset

__all__ = ["DatasetRef", "dataset_info", "merge", "push_local", "subset"]
