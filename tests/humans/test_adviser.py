"""The simulated adviser (right with a given probability, heard after a latency) and the
hands-off person of sequential tasks."""

from __future__ import annotations

import numpy as np
import pytest

from phri_data.errors import HumanModelError
from phri_data.humans import HUMANS
from phri_data.humans.adviser import HandsOff, SimulatedAdviser
from phri_data.testing import straight_path

OPTIONS = ("a", "b", "c")


def _advise(accuracy: float, n: int, seed: int = 0) -> list[str]:
    adviser: SimulatedAdviser[int] = SimulatedAdviser(accuracy=accuracy, latency_s=0.4)
    adviser.reset(lambda state: "b", np.random.default_rng(seed))
    return [adviser.advise(float(i), i, OPTIONS).option for i in range(n)]


def test_advice_is_right_with_the_given_probability_and_else_uniform() -> None:
    """4000 answers at accuracy 0.7: right 0.7 ± 0.03 (4 σ), each wrong option 0.15 ± 0.03."""
    answers = np.array(_advise(0.7, 4000))
    assert abs(np.mean(answers == "b") - 0.7) < 0.03
    for wrong in ("a", "c"):
        assert abs(np.mean(answers == wrong) - 0.15) < 0.03
    assert set(_advise(1.0, 200)) == {"b"}
    assert "b" not in _advise(0.0, 200)


def test_the_answer_comes_after_the_latency_and_repeats_with_the_seed() -> None:
    adviser: SimulatedAdviser[int] = SimulatedAdviser(accuracy=0.5, latency_s=0.4)
    adviser.reset(lambda state: "b", np.random.default_rng(1))
    advice = adviser.advise(2.0, 0, OPTIONS)
    assert (advice.requested_s, advice.arrives_s) == (2.0, pytest.approx(2.4))
    assert advice.correct == (advice.option == "b")
    assert _advise(0.5, 50, seed=3) == _advise(0.5, 50, seed=3)
    adviser.reset(lambda state: "b", np.random.default_rng(1))
    only = adviser.advise(0.0, 0, ("b",))
    assert only.option == "b" and only.correct  # nothing else to advise


def test_bad_settings_and_use_before_reset_are_errors() -> None:
    with pytest.raises(HumanModelError, match=r"accuracy must be in \[0, 1\], got 1.5"):
        SimulatedAdviser(accuracy=1.5)
    with pytest.raises(HumanModelError, match=r"latency_s must be in \[0, 60\] s, got -1"):
        SimulatedAdviser(latency_s=-1.0)
    with pytest.raises(HumanModelError, match="before reset"):
        SimulatedAdviser().advise(0.0, 0, OPTIONS)
    adviser: SimulatedAdviser[int] = SimulatedAdviser()
    adviser.reset(lambda state: "z", np.random.default_rng(0))
    with pytest.raises(HumanModelError, match="best option 'z' is not in"):
        adviser.advise(0.0, 0, OPTIONS)


def test_hands_off_pushes_nothing_and_keeps_the_persons_parameters() -> None:
    human = HUMANS.get("rational")()
    person = HandsOff(human)
    person.reset(straight_path(), np.random.default_rng(0))
    t = np.arange(100) * 1e-3
    far = np.tile([5.0, 5.0, 5.0], (100, 1))  # metres off the path: the wrapped one would push
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (100, 1))
    wrench = person.wrench(t, far, quat, np.zeros((100, 3)), np.zeros((100, 3)))
    assert wrench.shape == (100, 6) and not wrench.any()
    assert person.name == "rational" and person.params == human.params
    assert person.params_dict() == human.params_dict()
