"""Learners of the human's objective (one `Learner` protocol, one registry `LEARNERS`).

Registered here, explicitly, each by reference (its module is imported on the first
``LEARNERS.get`` of its name; `phri list learners` imports none) with the summary that
`phri list learners` prints. The protocol types below are imported on first use too
(``from phri_data.learners import Learner`` works as before).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from phri_data.registry import Registry, lazy_attributes

if TYPE_CHECKING:
    from phri_data.learners.base import (
        FeedbackLearner,
        Learner,
        LearnerContext,
        LearnerFactory,
        Observation,
    )

LEARNERS: Final[Registry[LearnerFactory]] = Registry(
    "learner", entry_point_group="phri_data.learners"
)

_BUILT_IN: Final = (
    (
        "none",
        "baseline:NoLearning",
        "impedance control only, no learning (CoRL 2017 condition A)",
    ),
    (
        "map",
        "map_update:MapLearner",
        "online MAP weight update after each correction (Bajcsy et al., CoRL 2017)",
    ),
    (
        "map-onefeat",
        "onefeat:OneFeatureLearner",
        "MAP update of the most-changed feature only (Bajcsy et al., HRI 2018)",
    ),
    (
        "qmdp",
        "qmdp:QmdpLearner",
        "Bayesian belief over a theta grid, plans on its expected value (QMDP)",
    ),
    (
        "rrc",
        "rrc.learner:RRCLearner",
        "reward-rational choice: one belief over theta from corrections, comparisons, "
        "demonstrations and e-stops; asks comparisons by information gain",
    ),
    # Collaborative RL learners (transport, reach)
    (
        "gp-q",
        "rl.gp_q:GPQLearner",
        "Q-learning with a sparse online GP Q function, Kalman-predicted human force and "
        "prediction-based action selection; Knox & Stone combination modes (combine=...)",
    ),
    (
        "hierarchical",
        "rl.hierarchical:HierarchicalLearner",
        "DMP motion policy optimised by PoWER on the task model, gp-q acting around it",
    ),
    # iLQR-MPC guidance (issue 14)
    (
        "mpc",
        "rl.mpc_gp_q:MPCLearner",
        "receding-horizon iLQR (crocoddyl) on the virtual impedance model alone: a_r = g(t) - a_h",
    ),
    (
        "mpc-gp-q",
        "rl.mpc_gp_q:MPCGPQLearner",
        "gp-q guided by the iLQR-MPC: actions bounded around g(t) - a_h, reward shaped by the "
        "human force along g, pre-trained on the task model",
    ),
    # Option-level MCTS with human advice (issue 14)
    (
        "mcts",
        "options.learner:MCTSLearner",
        "option-level MCTS with UCB1 over episodes (sequential tasks); a simulated person's "
        "advice taken with feedback_probability",
    ),
)
"""(name, ``module:attribute`` under ``phri_data.learners``, `phri list learners` summary)."""

for _name, _where, _summary in _BUILT_IN:
    LEARNERS.register(_name, f"phri_data.learners.{_where}", summary=_summary)
del _name, _where, _summary

LEARNER_SUMMARIES: Final = {name: summary for name, _, summary in _BUILT_IN}
"""The built-in learners' one-line summaries (as registered)."""

_LAZY: Final = dict.fromkeys(
    ("FeedbackLearner", "Learner", "LearnerContext", "LearnerFactory", "Observation"), "base"
)
"""The protocol types of `phri_data.learners.base`, imported on first use."""

__all__ = [
    "LEARNERS",
    "LEARNER_SUMMARIES",
    "FeedbackLearner",
    "Learner",
    "LearnerContext",
    "Observation",
]


__getattr__ = lazy_attributes(__name__, _LAZY)
