"""The simulated teacher: Boltzmann answers, response times, choices, parameters; keep-out zones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from phri_data.errors import HumanModelError
from phri_data.humans.stopping import StopChoices
from phri_data.humans.teacher import FeedbackTeacher, TeacherParams, logistic, teacher_params
from phri_data.tasks.zones import HUMAN_ZONE, BoxZone, TiltZone, keepout_zone

THETA = np.array([1.0, 2.0])


def _teacher(seed: int = 0, **overrides: float) -> FeedbackTeacher:
    return FeedbackTeacher(THETA, teacher_params(overrides), np.random.default_rng(seed))


@pytest.mark.parametrize(
    ("phi_a", "phi_b", "beta"),
    [
        ((1.0, 1.0), (1.5, 1.0), 1.0),  # Δcost = −0.5: P(A) = σ(0.5) ≈ 0.62
        ((1.0, 2.0), (1.0, 1.0), 1.0),  # Δcost = +2: P(A) ≈ 0.12
        ((0.0, 0.3), (0.2, 0.0), 4.0),  # Δcost = +0.4, β = 4: P(A) ≈ 0.17
    ],
)
def test_answer_frequencies_match_the_logistic_choice(
    phi_a: tuple[float, float], phi_b: tuple[float, float], beta: float
) -> None:
    teacher = _teacher(1, beta_comparison=beta)
    n = 20_000
    chosen_a = sum(teacher.compare(phi_a, phi_b)[0] == 0 for _ in range(n))
    delta = float(THETA @ np.subtract(phi_a, phi_b))
    p = logistic(-beta * delta)
    assert teacher.probability_a(phi_a, phi_b) == pytest.approx(p)
    assert abs(chosen_a / n - p) < 5.0 * math.sqrt(p * (1 - p) / n)


def test_an_indifferent_or_random_teacher_answers_half_and_half() -> None:
    teacher = _teacher(2, beta_comparison=0.0)
    n = 10_000
    chosen_a = sum(teacher.compare((0.0, 0.0), (5.0, 5.0))[0] == 0 for _ in range(n))
    assert abs(chosen_a / n - 0.5) < 5.0 * 0.5 / math.sqrt(n)


def test_response_times_are_positive_bounded_and_longer_for_harder_pairs() -> None:
    teacher = _teacher(3)
    p = teacher.params
    hard = np.array([teacher.compare((1.0, 1.0), (1.1, 1.0))[1] for _ in range(2000)])
    easy = np.array([teacher.compare((1.0, 1.0), (6.0, 1.0))[1] for _ in range(2000)])
    for times in (hard, easy):
        assert np.all(times > p.non_decision_s) and np.all(times <= p.max_response_s)
    # mean decision time ≈ T_max · tanh(x/2)/(x/2): ≈ 2.0 s at x = 0.1, ≈ 0.4 s at x = 5
    assert hard.mean() - easy.mean() > 1.0
    assert hard.mean() == pytest.approx(p.non_decision_s + 2.0, rel=0.1)
    assert teacher.mean_decision_s((0.0, 0.0), (0.0, 0.0)) == p.max_decision_s


def test_the_same_seed_gives_the_same_answers() -> None:
    a, b, other = _teacher(7), _teacher(7), _teacher(8)
    pair = ((1.0, 0.0), (0.0, 0.5))  # P(A) ≈ 0.5: answers vary from draw to draw
    answers = [a.compare(*pair) for _ in range(20)]
    assert answers == [b.compare(*pair) for _ in range(20)]
    assert answers != [other.compare(*pair) for _ in range(20)]
    assert len({chosen for chosen, _ in answers}) == 2


def test_boltzmann_choice_frequencies() -> None:
    teacher = _teacher(4, beta_demonstration=2.0)
    phis = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 1.0]])  # costs 0, 0.5, 2
    n = 20_000
    counts = np.bincount([teacher.choose_demonstration(phis) for _ in range(n)], minlength=3)
    weights = np.exp(-2.0 * np.array([0.0, 0.5, 2.0]))
    expected = weights / weights.sum()
    assert np.all(np.abs(counts / n - expected) < 5.0 * np.sqrt(expected * (1 - expected) / n))


def test_the_boltzmann_stop_comes_just_before_the_costly_part() -> None:
    # 10 waypoints; the plan costs 0.1 per waypoint in feature 0 (θ 1), and from waypoint 7
    # on 1 per waypoint in feature 1 (θ 2); the person's own plan costs 3 (0.3 / waypoint)
    k1 = np.array([0, 0, 0, 0, 0, 0, 1, 2, 3, 4], dtype=float)
    phi_run = np.stack([0.1 * np.arange(1, 11), k1], axis=1)  # stops at waypoints 1..10
    remaining = (10 - np.arange(1, 11)) / 10
    choices = StopChoices(np.arange(1.0, 11.0), phi_run, remaining, None)
    own = np.array([1.0, 1.0])  # θᵀΦ = 3
    p = _teacher(beta_estop=1.0).stop_probabilities(choices, own)
    assert p.sum() == pytest.approx(1.0)
    # cost 3 − 0.2 i up to waypoint 6 (each saves 0.3 − 0.1), then + 2 per waypoint: the mode
    # is waypoint 6 (P ≈ 0.25), the first e^-1 of it
    assert int(np.argmax(p)) == 5 and p[0] < 0.5 * p[5]
    assert p[6:].sum() < 0.1  # later stops ran into the costly part (P ≈ 0.05)
    draws = [_teacher(seed).choose_stop(choices, own) for seed in range(400)]
    assert abs(np.mean(np.array(draws) == 5) - p[5]) < 0.08


def test_parameters_are_validated_and_logged_whole() -> None:
    assert TeacherParams().to_dict()["beta_comparison"] == 1.0
    assert set(TeacherParams().to_dict()) >= {"beta_comparison", "beta_demonstration", "beta_estop"}
    with pytest.raises(HumanModelError, match="beta_comparison=-1"):
        teacher_params({"beta_comparison": -1.0})
    with pytest.raises(HumanModelError, match=r"unknown teacher parameter.*bogus"):
        teacher_params({"bogus": 1.0})
    with pytest.raises(HumanModelError, match="non_decision_s"):
        teacher_params({"non_decision_s": 20.0, "max_response_s": 10.0})


def test_keepout_zones() -> None:
    laptop = keepout_zone("laptop")
    assert laptop is not None
    assert laptop.contains(np.array([-0.79, -0.1, 0.3]))  # over the laptop
    assert not laptop.contains(np.array([-0.79, 0.5, 0.3]))
    cup = keepout_zone("cup")
    assert isinstance(cup, TiltZone)
    upright = np.eye(3)[:, [2, 1, 0]] * np.array([1.0, 1.0, -1.0])  # x-axis along world z
    tilted = Rotation.from_euler("y", 30.0, degrees=True).as_matrix() @ upright
    here = np.zeros(3)
    assert not cup.entered(here, upright) and cup.entered(here, tilted)
    assert cup.tilt_rad(tilted) == pytest.approx(np.deg2rad(30.0))
    assert keepout_zone("human") is HUMAN_ZONE
    box = keepout_zone("table")
    assert isinstance(box, BoxZone)
    inside = box.contains(np.array([[-0.6, -0.25, 0.4], [-0.6, -0.25, 0.1]]))
    assert inside.tolist() == [True, False]
    assert keepout_zone("transport") is None
