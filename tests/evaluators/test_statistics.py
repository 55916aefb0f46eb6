"""Statistics on data with known answers: IQM, CI coverage, paired tests, RM-ANOVA."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phri_data.evaluators.statistics import (
    bootstrap_ci,
    describe,
    iqm,
    paired_ratio_ci,
    paired_test,
    rm_anova,
    summary_rows,
)


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    assert iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -100.0]) == pytest.approx(3.5)
    assert iqm([7.0]) == 7.0


def test_bootstrap_ci_covers_the_true_mean_about_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(12345)
    true_mean, n, reps = 3.0, 25, 300
    covered = 0
    for i in range(reps):
        x = rng.normal(true_mean, 2.0, size=n)
        ci = bootstrap_ci(x, seed=i, n_resamples=2000)
        assert ci is not None and ci[0] < x.mean() < ci[1]
        covered += ci[0] <= true_mean <= ci[1]
    coverage = covered / reps
    # BCa undercovers slightly at n = 25; binomial SD at 95 % over 300 draws is 1.3 %
    assert 0.89 <= coverage <= 0.985, coverage


def test_bootstrap_ci_width_shrinks_like_one_over_sqrt_n() -> None:
    rng = np.random.default_rng(0)
    small = bootstrap_ci(rng.normal(0, 1, 25), n_resamples=4000)
    large = bootstrap_ci(rng.normal(0, 1, 400), n_resamples=4000)
    assert small is not None and large is not None
    ratio = (small[1] - small[0]) / (large[1] - large[0])
    assert 2.5 < ratio < 6.0  # sqrt(400 / 25) = 4


def test_bootstrap_is_seeded_and_degenerate_cases_are_defined() -> None:
    x = np.random.default_rng(1).normal(size=12)
    assert bootstrap_ci(x, seed=3) == bootstrap_ci(x, seed=3)
    assert bootstrap_ci([2.0, 2.0, 2.0]) == (2.0, 2.0)
    assert bootstrap_ci([1.0]) is None
    assert bootstrap_ci([]) is None


def test_describe_reports_sample_sd_and_nulls_when_undefined() -> None:
    d = describe([1.0, 2.0, 3.0, 4.0])
    assert d.n == 4 and d.mean == 2.5
    assert d.sd == pytest.approx(math.sqrt(5.0 / 3.0))  # ddof = 1
    assert d.ci_low is not None and d.ci_high is not None and d.ci_low < 2.5 < d.ci_high
    one = describe([5.0])
    assert (one.n, one.mean, one.sd, one.ci_low, one.iqm) == (1, 5.0, None, None, 5.0)
    assert describe([]).mean is None


def test_paired_t_matches_the_textbook_formula() -> None:
    rng = np.random.default_rng(7)
    base = rng.normal(10, 2, 12)
    other = base - 1.0 + rng.normal(0, 0.8, 12)
    keys = [f"s{i:02d}" for i in range(12)]
    res = paired_test(dict(zip(keys, other, strict=True)), dict(zip(keys, base, strict=True)))
    d = other - base
    t = d.mean() / (d.std(ddof=1) / math.sqrt(len(d)))
    assert res.n_pairs == 12
    assert res.t_stat == pytest.approx(t, rel=1e-12)
    assert res.diff_mean == pytest.approx(d.mean())
    assert res.ratio_baseline == pytest.approx(base.mean() / other.mean())
    assert res.t_p is not None and 0.0 < res.t_p < 0.01


def test_paired_tests_pair_by_session_not_by_position() -> None:
    base = {"a": 1.0, "b": 2.0, "c": 3.0, "d": 4.0, "e": 5.0}
    other = {"e": 4.0, "d": 3.0, "c": 2.0, "b": 1.0, "a": 0.0, "z": 99.0}  # z has no pair
    res = paired_test(other, base)
    assert res.n_pairs == 5 and res.diff_mean == pytest.approx(-1.0)


def test_wilcoxon_exact_p_when_every_difference_has_the_same_sign() -> None:
    keys = [f"s{i}" for i in range(10)]
    base = {k: 10.0 + i for i, k in enumerate(keys)}
    other = {k: v - (1.0 + 0.1 * i) for i, (k, v) in enumerate(base.items())}
    res = paired_test(other, base)
    assert res.wilcoxon_stat == 0.0
    assert res.wilcoxon_p == pytest.approx(2.0 / 2**10)  # two-sided exact: 2 of 1024 signs


def test_paired_tests_are_null_when_undefined() -> None:
    same = {"a": 1.0, "b": 2.0, "c": 3.0}
    res = paired_test(same, same)
    assert res.n_pairs == 3 and res.diff_mean == 0.0
    assert res.t_p is None and res.wilcoxon_p is None
    assert paired_test({"a": 1.0}, {"b": 1.0}).n_pairs == 0


def _rm_anova_by_hand(y: np.ndarray) -> tuple[float, float, float]:
    """One-way RM-ANOVA of y (subjects, conditions): F, df1, df2 from sums of squares."""
    n, k = y.shape
    grand = y.mean()
    ss_cond = n * ((y.mean(axis=0) - grand) ** 2).sum()
    ss_subj = k * ((y.mean(axis=1) - grand) ** 2).sum()
    ss_err = ((y - grand) ** 2).sum() - ss_cond - ss_subj
    df1, df2 = k - 1, (k - 1) * (n - 1)
    return (ss_cond / df1) / (ss_err / df2), df1, df2


def test_rm_anova_matches_sums_of_squares_and_equals_t_squared_for_two() -> None:
    rng = np.random.default_rng(3)
    sessions = [f"s{i}" for i in range(8)]
    subject = rng.normal(0, 3, 8)
    y = np.stack([subject + mu + rng.normal(0, 1, 8) for mu in (0.0, 0.5, 2.0)], axis=1)
    data = {name: dict(zip(sessions, y[:, j], strict=True)) for j, name in enumerate("abc")}
    res = rm_anova(data, sessions)
    f, df1, df2 = _rm_anova_by_hand(y)
    assert res is not None and res.learners == ("a", "b", "c") and res.n_subjects == 8
    f_value = res.F
    assert f_value == pytest.approx(f, rel=1e-9)
    assert (res.df_num, res.df_den) == (df1, df2)
    two = rm_anova({"a": data["a"], "c": data["c"]}, sessions)
    t = paired_test(data["c"], data["a"])
    assert two is not None and t.t_stat is not None
    f_two = two.F
    assert f_two == pytest.approx(t.t_stat**2, rel=1e-9)
    assert two.p == pytest.approx(t.t_p, rel=1e-6)


def test_rm_anova_uses_only_learners_with_complete_data() -> None:
    sessions = ["s1", "s2", "s3"]
    full = {"s1": 1.0, "s2": 2.0, "s3": 4.0}
    res = rm_anova({"a": full, "b": {"s1": 2.0, "s2": 2.5, "s3": 7.0}, "c": {"s1": 1.0}}, sessions)
    assert res is not None and res.learners == ("a", "b")
    assert rm_anova({"a": full, "c": {"s1": 1.0}}, sessions) is None


def test_summary_rows_per_task_learner_metric_with_baseline_tests() -> None:
    rows = []
    for i in range(6):
        for learner, effort in (("none", 10.0 + i), ("map", 4.0 + 0.5 * i), ("x", None)):
            rows.append(
                {
                    "session_id": f"s{i}",
                    "learner": learner,
                    "task": "cup",
                    "mode": "closed-loop",
                    "effort_l2_Nm": effort,
                    "regret": None,
                }
            )
    out = summary_rows(rows, ["effort_l2_Nm", "regret"], n_resamples=999)
    assert [(r["learner"], r["metric"]) for r in out] == [
        ("map", "effort_l2_Nm"),
        ("none", "effort_l2_Nm"),
    ]
    learned, none = out
    assert none["baseline"] is None and none["t_p"] is None and none["n"] == 6
    assert learned["baseline"] == "none" and learned["n_pairs"] == 6
    assert learned["ratio_baseline"] == pytest.approx(12.5 / 5.25)
    assert learned["wilcoxon_p"] == pytest.approx(2.0 / 2**6)
    assert learned["anova_learners"] == "map,none" and learned["anova_n"] == 6
    assert learned["anova_F"] == pytest.approx(learned["t_stat"] ** 2)


def test_paired_ratio_ci_resamples_pairs_and_brackets_the_ratio_of_means() -> None:
    rng = np.random.default_rng(11)
    scale = rng.uniform(1.0, 100.0, 12)  # participants differ in scale; pairs share it
    baseline, learned = 3.0 * scale, scale * rng.uniform(0.9, 1.1, 12)
    ci = paired_ratio_ci(baseline, learned)
    assert ci is not None
    ratio = baseline.mean() / learned.mean()
    assert ci[0] < ratio < ci[1]
    assert ci[1] - ci[0] < 0.5  # pairing removes the scale spread: a tight interval
    assert paired_ratio_ci([2.0, 2.0], [1.0, 1.0]) == (2.0, 2.0)
    assert paired_ratio_ci([2.0], [1.0]) is None
    with pytest.raises(ValueError, match="differ in shape"):
        paired_ratio_ci([1.0, 2.0], [1.0, 2.0, 3.0])
