"""An example phri-data plug-in package: the learner `mine` and the simulated human `steady`.

phri-data finds both through the entry points in this package's pyproject.toml (groups
``phri_data.learners`` and ``phri_data.humans``) once it is installed; nothing here registers
anything at import time.
"""

from phri_plugin_example.human import STEADY, steady_human
from phri_plugin_example.learner import AnnealedMapLearner

__all__ = ["STEADY", "AnnealedMapLearner", "steady_human"]
