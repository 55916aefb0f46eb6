"""Scientific check: the direction of the CoRL 2017 objective results in simulation.

10 simulated participants per task (the calibrated corl2017 human, varied; the study robot's
profile), closed-loop, map vs none on cup, table and laptop: on every task, effort, interaction
time and regret must be lower with map, i.e. the 95 % CI of the geometric mean ratio none/map
lies above 1, and map's mean final task weight must reach half of θ*. The effect sizes are
printed next to the study's (Bajcsy et al., CoRL 2017: effort 2.7 / 3.0 / 4.8, interaction time
2.3 / 2.2 / 4.5); run with ``-s`` to see them. `benchmarks/scientific_check.py` runs it over 5
seed blocks.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from phri_data.evaluators.scientific_check import (
    METRICS,
    TASKS,
    check_metric,
    geometric_mean_ratio,
    run_scientific_check,
)


@pytest.mark.slow
def test_map_beats_none_on_effort_interaction_time_and_regret(tmp_path: Path) -> None:
    check = run_scientific_check(tmp_path, jobs=2)
    print("\n" + check.text())
    assert [(c.task, c.metric) for c in check.checks] == [(t, m) for t in TASKS for m in METRICS]
    assert all(c.n_pairs == 10 for c in check.checks)
    assert check.passed, "scientific check failed:\n" + check.text()
    for c in check.checks:
        assert c.gm_ci is not None and c.gm_ci[0] <= c.gm_ratio <= c.gm_ci[1]
        assert c.ratio_ci is not None and c.ratio_ci[0] <= c.ratio <= c.ratio_ci[1]
    learned = [(w.task, w.theta_star, w.n) for w in check.learned]
    assert learned == [("cup", 1.0, 10), ("table", 1.0, 10), ("laptop", 10.0, 10)]
    assert all(0.5 * w.theta_star <= w.mean_final <= w.theta_star for w in check.learned)
    assert "| cup | 1 | " in check.text() and "corl2017" in check.text()
    assert "(168.8)" in check.text()  # the study's mean effort without learning, cup
    report = (check.evaluation_dir / "report.md").read_text()
    assert "Comparison with Bajcsy et al., CoRL 2017" in report
    assert (tmp_path / "scientific_check.md").read_text() == check.text()


def test_geometric_mean_ratio_is_the_exponentiated_paired_log_t_interval() -> None:
    none = np.array([10.0, 20.0, 40.0, 5.0])
    learned = np.array([5.0, 5.0, 10.0, 5.0])
    gm, ci = geometric_mean_ratio(none, learned, 0.0)
    logs = np.log(none / learned)
    assert gm == pytest.approx(math.exp(logs.mean()))
    half = 3.182446305284263 * logs.std(ddof=1) / 2.0  # t(0.975, df = 3)
    assert ci == pytest.approx((math.exp(logs.mean() - half), math.exp(logs.mean() + half)))
    assert geometric_mean_ratio(np.array([0.0]), np.array([0.0]), 0.1) == (1.0, None)
    assert geometric_mean_ratio(np.array([1.0, -2.0]), np.array([1.0, 1.0]), 0.1) == (None, None)


def _rows(task: str, none: list[float], learned: list[float]) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    for i, (b, x) in enumerate(zip(none, learned, strict=True)):
        rows.append({"task": task, "learner": "none", "session_id": f"s{i}", "regret": b})
        rows.append({"task": task, "learner": "map", "session_id": f"s{i}", "regret": x})
    return rows


def test_one_participant_learning_hurt_badly_does_not_flip_a_clear_effect() -> None:
    """Nine participants helped fourfold, one made 1.5× worse by a large amount: the effect is
    clear on the log scale, while the ratio of means' CI reaches below 1."""
    none = [4.0, 8.0, 6.0, 12.0, 5.0, 9.0, 7.0, 10.0, 6.0, 40.0]
    learned = [1.0, 2.0, 1.5, 3.0, 1.2, 2.2, 1.8, 2.5, 1.5, 60.0]
    check = check_metric(_rows("table", none, learned), "table", "regret")
    assert check.passed and check.wins == 9
    assert check.ratio_ci is not None and check.ratio_ci[0] < 1.0


def test_no_effect_fails() -> None:
    rng = np.random.default_rng(3)
    none = list(rng.uniform(5.0, 10.0, 10))
    learned = [v * f for v, f in zip(none, rng.uniform(0.8, 1.25, 10), strict=True)]
    check = check_metric(_rows("cup", none, learned), "cup", "regret")
    assert not check.passed
    assert check.gm_ci is not None and check.gm_ci[0] < 1.0 < check.gm_ci[1]


def test_a_weight_that_map_did_not_learn_fails_the_check(tmp_path: Path) -> None:
    from phri_data.evaluators.scientific_check import LearnedWeight, MetricCheck, ScientificCheck

    ok = MetricCheck(
        "cup", "effort_l2_Nm", 10, 5.0, 1.0, 4.0, (2.0, 6.0), 5.0, (3.0, 7.0), 10, 0.01, 0.01
    )
    learned = (LearnedWeight("cup", 1.0, 0.9, 10), LearnedWeight("laptop", 10.0, 4.0, 10))
    check = ScientificCheck((ok,), tmp_path, tmp_path, learned=learned)
    assert not check.passed and check.failures() == [learned[1]]
    assert "| laptop | 10 | 4 | 0.40 | NO |" in check.text()
    assert ScientificCheck((ok,), tmp_path, tmp_path, learned=learned[:1]).passed
