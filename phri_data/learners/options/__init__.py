"""Option-level learners for sequential tasks: `mcts` (MCTS with UCB1 over option sequences,
with a simulated person's advice). See `mcts` for the search and `learner` for the session."""

from __future__ import annotations

from phri_data.learners.options.learner import MCTSLearner, pending_advice
from phri_data.learners.options.mcts import OptionTree, TreeWalk, search

__all__ = ["MCTSLearner", "OptionTree", "TreeWalk", "pending_advice", "search"]
