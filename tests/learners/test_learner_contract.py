"""Contract tests over every registered learner and objective task (`phri_data.testing`, the
checks a plug-in author runs on their own learner)."""

from __future__ import annotations

import numpy as np
import pytest

from phri_data import testing
from phri_data.learners import LEARNERS, Observation
from phri_data.learners.context import build_learner_context
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS

OBJECTIVE_TASKS = [n for n in TASKS.names() if TASKS.get(n).kind == "objective"]


def _skip_if_not_applicable(name: str, task: str) -> None:
    if not LEARNERS.get(name)().applies_to(TASKS.get(task).kind):
        pytest.skip(f"{name} does not apply to {TASKS.get(task).kind} task {task}")


@pytest.mark.parametrize("name", LEARNERS.names())
@pytest.mark.parametrize("task", ["cup", "laptop"])
def test_same_seed_same_output_no_nan_and_bounds(name: str, task: str) -> None:
    _skip_if_not_applicable(name, task)
    testing.check_learner_reproducible(LEARNERS.get(name), task)


@pytest.mark.parametrize("name", LEARNERS.names())
@pytest.mark.parametrize("task", OBJECTIVE_TASKS)
def test_reset_is_clean(name: str, task: str) -> None:
    _skip_if_not_applicable(name, task)
    testing.check_learner_reset(LEARNERS.get(name), task)


@pytest.mark.parametrize("name", LEARNERS.names())
def test_use_before_reset_is_an_error(name: str) -> None:
    testing.check_learner_needs_reset(LEARNERS.get(name))


@pytest.mark.parametrize("name", LEARNERS.names())
def test_state_is_json_and_the_name_is_the_registered_one(name: str) -> None:
    _skip_if_not_applicable(name, "cup")
    testing.check_learner_state(LEARNERS.get(name), "cup", name=name)


@pytest.mark.parametrize("name", LEARNERS.names())
def test_no_nan_over_a_long_noisy_session(name: str) -> None:
    """A full 15 s session of noisy interaction samples (150 at 10 Hz, two thirds pushing)."""
    _skip_if_not_applicable(name, "table")
    testing.check_learner_long_session(LEARNERS.get(name), "table")


def test_the_checks_catch_a_broken_learner() -> None:
    """Each check fails, naming the learner, on a learner that breaks the part it checks."""
    from phri_data.learners.base import LearnerContext
    from phri_data.learners.baseline import NoLearning
    from phri_data.learners.map_update import MapLearner

    class Unclipped(MapLearner):
        name = "unclipped"

        def observe(self, obs: Observation) -> None:
            super().observe(obs)
            if self.theta_ is not None and obs.interacting:
                self.theta_ = self.theta_ + 100.0  # leaves [0, θ_max]

    class Sticky(MapLearner):
        name = "sticky"

        def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
            kept = self.deformed_  # reset forgets to clear it
            super().reset(context, rng)
            self.deformed_ = kept

    class Unseeded(NoLearning):
        name = "unseeded"

        def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
            super().reset(context, rng)
            self.theta_ = np.random.default_rng().uniform(0.0, 0.5, len(context.theta0))

    with pytest.raises(AssertionError, match=r"'unclipped' on 'cup': θ̂ .* outside \[0, θ_max"):
        testing.check_learner_reproducible(Unclipped, "cup")
    with pytest.raises(AssertionError, match="'unseeded' on 'cup': two runs with seed 3 differ"):
        testing.check_learner_reproducible(Unseeded, "cup")
    with pytest.raises(AssertionError, match="'sticky' on 'table': deformed_ is not None"):
        testing.check_learner_reset(Sticky, "table")
    with pytest.raises(AssertionError, match=r"applies_to\('collaborative'\) is False"):
        testing.check_learner_applies(MapLearner, "transport")
    with pytest.raises(AssertionError, match="not the registered name 'mine'"):
        testing.check_learner_state(MapLearner, "cup", name="mine")


def test_map_moves_weight_with_the_push_direction() -> None:
    """A push that lowers the EE deforms the plan downward: the table weight rises."""
    task = TASKS.get("table")
    kin = ArmKinematics()
    context = build_learner_context(task, kin)
    learner = LEARNERS.get("map")()
    learner.reset(context, np.random.default_rng(0))
    plan = learner.plan()
    q = plan.waypoints_rad[5]
    down = kin.jacobian(q).T @ np.array([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
    learner.observe(
        Observation(
            t_s=float(plan.t_s[5]),
            q_rad=q,
            qd_rad_s=np.zeros(7),
            tau_human_Nm=down,
            interacting=True,
            ee_pos_world_m=kin.ee_position(q),
            wrench_ee_N=np.zeros(6),
        )
    )
    assert learner.theta_ is not None and learner.theta_[1] > 0.0
    assert learner.deformed_ is not None and learner.plan_version_ == 2
