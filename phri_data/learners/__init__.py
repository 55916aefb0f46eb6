"""Learners of the human's objective (one `Learner` protocol, one registry `LEARNERS`)."""

from __future__ import annotations

from phri_data.learners.base import Learner, LearnerContext, LearnerFactory, Observation
from phri_data.learners.baseline import NoLearning
from phri_data.learners.map_update import MapLearner
from phri_data.learners.onefeat import OneFeatureLearner
from phri_data.learners.qmdp import QmdpLearner
from phri_data.registry import Registry

LEARNERS: Registry[LearnerFactory] = Registry("learner", entry_point_group="phri_data.learners")
LEARNERS.register("none", NoLearning)
LEARNERS.register("map", MapLearner)
LEARNERS.register("map-onefeat", OneFeatureLearner)
LEARNERS.register("qmdp", QmdpLearner)

LEARNER_SUMMARIES = {
    "none": "impedance control only, no learning (CoRL 2017 condition A)",
    "map": "online MAP weight update after each correction (Bajcsy et al., CoRL 2017)",
    "map-onefeat": "MAP update of the most-changed feature only (Bajcsy et al., HRI 2018)",
    "qmdp": "Bayesian belief over a theta grid, plans on its expected value (QMDP)",
}

__all__ = ["LEARNERS", "LEARNER_SUMMARIES", "Learner", "LearnerContext", "Observation"]

# Collaborative RL learners (transport, reach): appended so that parallel edits above stay apart.
from phri_data.learners.rl import GPQLearner, HierarchicalLearner  # noqa: E402

LEARNERS.register("gp-q", GPQLearner)
LEARNERS.register("hierarchical", HierarchicalLearner)
LEARNER_SUMMARIES["gp-q"] = (
    "Q-learning with a sparse online GP Q function, Kalman-predicted human force and "
    "prediction-based action selection; Knox & Stone combination modes (combine=...)"
)
LEARNER_SUMMARIES["hierarchical"] = (
    "DMP motion policy optimised by PoWER on the task model, gp-q acting around it"
)

# iLQR-MPC guidance (issue 14): appended.
from phri_data.learners.rl.mpc_gp_q import MPCGPQLearner, MPCLearner  # noqa: E402

LEARNERS.register("mpc", MPCLearner)
LEARNERS.register("mpc-gp-q", MPCGPQLearner)
LEARNER_SUMMARIES["mpc"] = (
    "receding-horizon iLQR (crocoddyl) on the virtual impedance model alone: a_r = g(t) - a_h"
)
LEARNER_SUMMARIES["mpc-gp-q"] = (
    "gp-q guided by the iLQR-MPC: actions bounded around g(t) - a_h, reward shaped by the "
    "human force along g, pre-trained on the task model"
)

# Option-level MCTS with human advice (issue 14): appended.
from phri_data.learners.options import MCTSLearner  # noqa: E402

LEARNERS.register("mcts", MCTSLearner)
LEARNER_SUMMARIES["mcts"] = (
    "option-level MCTS with UCB1 over episodes (sequential tasks); a simulated person's advice "
    "taken with feedback_probability"
)
