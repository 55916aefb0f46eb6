"""The calibration loss: log ratio of means and KS per task × metric."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phri_data.calibration.behaviour import BEHAVIOUR_METRICS, METRIC_NAMES
from phri_data.calibration.loss import metric_distance, task_distances, total_loss


def _sessions(scale: float, n: int = 20, seed: int = 0) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [{m: float(scale * rng.uniform(1.0, 2.0)) for m in METRIC_NAMES} for _ in range(n)]


def test_identical_sessions_are_at_distance_zero() -> None:
    real = {"cup": _sessions(1.0), "table": _sessions(3.0, seed=1)}
    assert total_loss(task_distances(real, real)) == 0.0


def test_log_ratio_and_ks_measure_size_and_shape() -> None:
    metric = BEHAVIOUR_METRICS[0]
    real = _sessions(100.0)
    double = [{k: 2 * v for k, v in r.items()} for r in real]
    d = metric_distance("cup", metric, real, double)
    mean = np.mean([r[metric.name] for r in real])
    assert d.ratio == pytest.approx((2 * mean + metric.delta) / (mean + metric.delta))
    assert d.ks > 0.5  # the doubled values hardly overlap
    assert d.term == pytest.approx(metric.weight * (d.log_ratio**2 + d.ks))
    closer = metric_distance(
        "cup", metric, real, [{k: 1.1 * v for k, v in r.items()} for r in real]
    )
    assert closer.term < d.term


def test_a_metric_defined_on_one_side_only_costs_the_most() -> None:
    metric = next(m for m in BEHAVIOUR_METRICS if m.name == "first_onset_s")
    real = [{"first_onset_s": 3.0}, {"first_onset_s": 4.0}]
    never = [{"first_onset_s": math.nan}] * 3
    d = metric_distance("cup", metric, real, never)
    assert d.n_sim == 0 and d.term == pytest.approx(2 * metric.weight)
    assert metric_distance("cup", metric, never, never).term == 0.0


def test_loss_is_a_mean_over_tasks() -> None:
    real = {"cup": _sessions(1.0)}
    sim = {"cup": _sessions(2.0, seed=3)}
    one = total_loss(task_distances(real, sim))
    both = total_loss(task_distances({**real, "t2": real["cup"]}, {**sim, "t2": sim["cup"]}))
    assert both == pytest.approx(one) and one > 0
