"""Contract tests over every registered simulated human, plus parameter validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from phri_data import testing
from phri_data.errors import HumanModelError, RegistryError, TaskError
from phri_data.humans import (
    HUMANS,
    HumanModel,
    HumanParams,
    PathSampler,
    PreferredPath,
    RationalHuman,
    in_contact,
    make_factory,
    sample_participant,
)
from phri_data.humans.params import (
    PARTICIPANT_DELAY_SHIFT_S,
    PARTICIPANT_FORCE_SCALE,
    PARTICIPANT_STIFFNESS_SCALE,
)
from phri_data.tasks.features import KEEPOUT_RADIUS_M, LAPTOP_CENTER_WORLD_M, PoseCost

F64 = NDArray[np.float64]
ALL = HUMANS.names()
BLOCK = testing.BLOCK  # physics samples per block (100 ms at 1 kHz)
DT = testing.DT_S
make_path = testing.straight_path
rollout = testing.rollout
OFFSET = np.array(testing.OFFSET_M)  # beyond every preset's threshold


def test_registry_has_all_presets() -> None:
    assert set(ALL) >= {"rational", "oracle", "stochastic", "myopic", "mistake", "lazy", "novice"}
    with pytest.raises(RegistryError, match="valid: "):
        HUMANS.get("no-such-human")


@pytest.mark.parametrize("name", ALL)
def test_is_protocol(name: str) -> None:
    testing.check_human_protocol(HUMANS.get(name), name)


@pytest.mark.parametrize("name", ALL)
def test_same_seed_same_output(name: str) -> None:
    testing.check_human_reproducible(HUMANS.get(name))


@pytest.mark.parametrize("name", ALL)
def test_reset_is_clean(name: str) -> None:
    testing.check_human_reset(HUMANS.get(name))


@pytest.mark.parametrize("name", ALL)
def test_shapes_finite_bounded(name: str) -> None:
    testing.check_human_bounded(HUMANS.get(name))


@pytest.mark.parametrize("name", ALL)
def test_zero_wrench_on_preferred_path(name: str) -> None:
    testing.check_human_quiet_on_path(HUMANS.get(name))


@pytest.mark.parametrize("name", ALL)
def test_push_points_back_toward_path(name: str) -> None:
    if HUMANS.get(name)().params.mistake_prob > 0:
        pytest.skip("the mistake preset may push the wrong way by design")
    testing.check_human_pushes_back(HUMANS.get(name))


@pytest.mark.parametrize("name", ALL)
def test_params_json_complete_and_recreate(name: str) -> None:
    testing.check_human_params(HUMANS.get(name))


def test_the_checks_catch_a_broken_human() -> None:
    """Each check fails, naming the human, on a model that breaks the part it checks."""
    strong_params = HUMANS.get("rational")().params.replace(max_force_N=100.0, stiffness_N_m=500.0)
    strong = make_factory("strong", strong_params)

    class Restless(RationalHuman):
        def wrench(self, *args: object) -> F64:
            return super().wrench(*args) + 0.5  # type: ignore[arg-type]

    class Unrecorded(RationalHuman):
        def params_dict(self) -> dict[str, float | int | str]:
            return {"model": self.name, "max_force_N": self.params.max_force_N}

    with pytest.raises(AssertionError, match="'rational': name is not the registered name 'x'"):
        testing.check_human_protocol(HUMANS.get("rational"), "x")
    with pytest.raises(AssertionError, match="'restless': pushes a robot that is on its path"):
        testing.check_human_quiet_on_path(lambda: Restless(name="restless"))
    with pytest.raises(AssertionError, match=r"'strong': largest push component .* outside"):
        testing.check_human_pushes_back(strong)
    testing.check_human_pushes_back(strong, force_range_N=(10.0, 100.0))
    with pytest.raises(AssertionError, match=r"'unrecorded': params_dict\(\) keys differ"):
        testing.check_human_params(lambda: Unrecorded(name="unrecorded"))


def test_keyword_override_and_validation() -> None:
    h = HUMANS.get("rational")(max_force_N=30)
    assert h.params.max_force_N == 30.0 and isinstance(h.params.max_force_N, float)
    w = rollout(h, 0, np.array([0.0, 0.3, 0.0]))
    assert np.linalg.norm(w[:, :3], axis=1).max() <= 30.0 + 1e-9
    with pytest.raises(HumanModelError, match="unknown human parameter"):
        HUMANS.get("rational")(max_fource_N=30)


FLOAT_FIELDS = [f.name for f in dataclasses.fields(HumanParams) if f.type in ("float", float)]


@pytest.mark.parametrize("field", FLOAT_FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0])
def test_bad_float_params_raise(field: str, bad: float) -> None:
    with pytest.raises(HumanModelError, match=field):
        HumanParams(**{field: bad})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("reaction_delay_s", 0.05),
        ("reaction_delay_s", 0.0999),
        ("n_lookahead", 0),
        ("n_lookahead", 2.5),
        ("mistake_prob", 1.5),
        ("release_ratio", 1.0),
        ("fatigue_rate", 1.0),
        ("reference", "somewhere"),
        ("beta", "high"),
        ("max_force_N", True),
    ],
)
def test_bad_params_raise(field: str, value: object) -> None:
    with pytest.raises(HumanModelError, match=field):
        HumanParams(**{field: value})  # type: ignore[arg-type]
    with pytest.raises(HumanModelError, match=field):
        HUMANS.get("oracle")(**{field: value})


def test_wrench_input_validation() -> None:
    h = HUMANS.get("rational")()
    t = np.arange(BLOCK) * DT + 0.5
    p, q, z = np.zeros((BLOCK, 3)), np.tile([0, 0, 0, 1.0], (BLOCK, 1)), np.zeros((BLOCK, 3))
    with pytest.raises(HumanModelError, match="reset"):
        h.wrench(t, p, q, z, z)
    h.reset(make_path(), np.random.default_rng(0))
    with pytest.raises(HumanModelError, match="ee_quat"):
        h.wrench(t, p, q[:, :3], z, z)
    bad = p.copy()
    bad[3, 1] = np.nan
    with pytest.raises(HumanModelError, match="NaN"):
        h.wrench(t, bad, q, z, z)
    h.wrench(t, p, q, z, z)
    with pytest.raises(HumanModelError, match="previous block"):
        h.wrench(t, p, q, z, z)
    with pytest.raises(HumanModelError):
        RationalHuman("oracle")  # type: ignore[arg-type]


def test_mistake_pushes_away() -> None:
    h = HUMANS.get("mistake")(mistake_prob=1.0)
    w = rollout(h, 0, OFFSET, n_blocks=10)
    mask = in_contact(w)
    assert mask.any()
    assert (w[mask, :3] @ (-OFFSET / np.linalg.norm(OFFSET))).mean() < 0.0
    assert isinstance(h, RationalHuman) and h.corrections_[0]["mistake"] == 1


def test_hysteresis_push_stops_when_robot_yields() -> None:
    """Closed loop: a compliant point-mass robot yields, the error drops, the push ends."""
    h = HUMANS.get("oracle")(stiffness_N_m=400.0, damping_N_s_m=30.0)
    path = make_path()
    sampler = PathSampler(path)
    h.reset(path, np.random.default_rng(0))
    assert isinstance(h, RationalHuman)
    n_delay = round(h.params.reaction_delay_s / DT)
    n = 40 * BLOCK
    x, v = np.zeros((n, 3)), np.zeros((n, 3))
    pos, vel = sampler.pose(np.array([0.0]))[0][0] + OFFSET, np.zeros(3)
    wr = np.zeros((n, 6))
    m, k = 2.0, 100.0  # robot: 2 kg, holds its (offset) plan with 100 N/m
    c = 2 * math.sqrt(k * m)
    for b in range(40):
        idx = np.arange(b * BLOCK, (b + 1) * BLOCK)
        t = idx * DT
        src = np.maximum(idx - n_delay, 0)
        q_obs = sampler.pose(np.maximum(t - h.params.reaction_delay_s, 0.0))[1]
        xs = x[src] if b else np.tile(pos, (BLOCK, 1))
        wr[idx] = h.wrench(t, xs, q_obs, v[src], np.zeros((BLOCK, 3)))
        for i in idx:
            plan = sampler.pose(np.array([i * DT]))[0][0] + OFFSET
            acc = (k * (plan - pos) - c * vel + wr[i, :3]) / m
            vel = vel + acc * DT
            pos = pos + vel * DT
            x[i], v[i] = pos, vel
    contact = in_contact(wr)
    assert contact.any() and not contact[-BLOCK:].all(), "the push must end"
    events = [c for c in h.corrections_]
    assert 1 <= len(events) < 40


def test_fatigue_weakens_and_delays() -> None:
    h = HUMANS.get("rational")(fatigue_rate=0.2, threshold_growth=0.1, max_push_s=0.3)
    assert isinstance(h, RationalHuman)
    w = rollout(h, 0, np.array([0.0, 0.08, 0.0]), n_blocks=60)
    fatigue = [c["fatigue_gain"] for c in h.corrections_]
    assert len(fatigue) >= 3
    np.testing.assert_allclose(np.array(fatigue, dtype=float), 0.8 ** np.arange(len(fatigue)))
    # thresholds grow 10 % per correction: a constant 8 cm error stops triggering pushes
    assert 0.05 * 1.1**h.n_corrections_ > 0.08
    assert not in_contact(w)[-2000:].any()


def test_typical_push_magnitude() -> None:
    """Just past the threshold (6 cm) the rational human pushes with 10-40 N."""
    h = HUMANS.get("rational")(force_noise_N=0.0)
    w = rollout(h, 0, np.array([0.0, 0.06, 0.0]), n_blocks=5)
    f = np.linalg.norm(w[in_contact(w), :3], axis=1)
    assert f.size and 10.0 <= np.median(f) <= 40.0


def test_orientation_push() -> None:
    """A 0.6 rad yaw error makes the human twist back (torque along -error axis)."""
    path = make_path()
    sampler = PathSampler(path)
    h = HUMANS.get("oracle")()
    h.reset(path, np.random.default_rng(0))
    t = 1.0 + np.arange(BLOCK) * DT
    p, q = sampler.pose(t - 0.1)
    twist = np.array([0.0, 0.0, np.sin(0.3), np.cos(0.3)])  # +0.6 rad about z (world)
    from phri_data.robot.rotations import quat_mul

    q_bad = quat_mul(np.broadcast_to(twist, q.shape), q)
    w = h.wrench(t, p, q_bad, np.zeros((BLOCK, 3)), np.zeros((BLOCK, 3)))
    on = in_contact(w)
    assert on.any()
    assert np.all(w[on, 5] < 0.0)  # pushes back about -z
    assert np.linalg.norm(w[:, 3:], axis=1).max() <= h.params.max_torque_Nm + 1e-12


def test_nearest_reference_ignores_lag_along_path() -> None:
    """Robot on the path but 1.4 s late: a time-indexed human pushes, the default one does not."""
    lag = np.array([-0.07, 0.0, 0.0])  # 0.05 m/s * 1.4 s behind, still on the path line
    timed = HUMANS.get("rational")(reference="time")
    nearest = HUMANS.get("rational")(nearest_window_s=2.0)
    assert in_contact(rollout(timed, 0, lag, n_blocks=10, t_start_s=2.0)).any()
    assert not in_contact(rollout(nearest, 0, lag, n_blocks=10, t_start_s=2.0)).any()


def test_beta_limits() -> None:
    """β = 1e4 (oracle) always takes the best-scoring candidate; β = 0 spreads the choice."""
    best = HUMANS.get("rational")(beta=1e4, force_noise_N=0.0, torque_noise_Nm=0.0)
    assert isinstance(best, RationalHuman)
    best.reset(make_path(), np.random.default_rng(0))
    s = 2.0
    p, q = PathSampler(make_path()).pose(np.array([s]))
    scores = best._scores(s, p[0] + OFFSET, q[0], np.zeros(3), np.zeros(3))
    picks = set()
    for seed in range(10):
        best.reset(make_path(), np.random.default_rng(seed))
        best._onset(s + 0.2, s, p[0] + OFFSET, q[0], np.zeros(3), np.zeros(3), best._rng)  # type: ignore[arg-type]
        picks.add(best.corrections_[0]["score"])
    assert picks == {float(scores.max())}
    uniform = HUMANS.get("rational")(beta=0.0)
    assert isinstance(uniform, RationalHuman)
    chosen = set()
    for seed in range(30):
        uniform.reset(make_path(), np.random.default_rng(seed))
        uniform._onset(s + 0.2, s, p[0] + OFFSET, q[0], np.zeros(3), np.zeros(3), uniform._rng)  # type: ignore[arg-type]
        c = uniform.corrections_[0]
        chosen.add((c["lookahead_s"], c["gain"]))
    assert len(chosen) > 3


def test_sample_participant() -> None:
    base = HUMANS.get("rational")().params
    rng = np.random.default_rng(7)
    people = [sample_participant(base, rng) for _ in range(10)]
    assert len(set(people)) == 10
    for p in people:
        assert isinstance(p, HumanParams)
        ratio = p.stiffness_N_m / base.stiffness_N_m
        assert PARTICIPANT_STIFFNESS_SCALE[0] <= ratio <= PARTICIPANT_STIFFNESS_SCALE[1]
        assert math.isclose(p.damping_N_s_m / base.damping_N_s_m, ratio)
        f = p.max_force_N / base.max_force_N
        assert PARTICIPANT_FORCE_SCALE[0] <= f <= PARTICIPANT_FORCE_SCALE[1]
        shift = p.reaction_delay_s - base.reaction_delay_s
        assert PARTICIPANT_DELAY_SHIFT_S[0] - 1e-12 <= shift <= PARTICIPANT_DELAY_SHIFT_S[1] + 1e-12
        assert p.reaction_delay_s >= 0.1
    again = [sample_participant(base, np.random.default_rng(7)) for _ in range(1)]
    assert again[0] == people[0]
    # extreme bases stay valid after variation
    oracle = HUMANS.get("oracle")().params
    for seed in range(20):
        sample_participant(oracle, np.random.default_rng(seed))
    # a participant runs like any preset
    h = RationalHuman(people[0], name="rational")
    assert np.all(np.isfinite(rollout(h, 0, OFFSET, n_blocks=5)))


def test_last_events_and_contact_mask() -> None:
    h = HUMANS.get("oracle")(max_push_s=0.5)
    assert isinstance(h, RationalHuman)
    path = make_path()
    sampler = PathSampler(path)
    h.reset(path, np.random.default_rng(0))
    kinds: list[str] = []
    for b in range(20):
        t = 0.5 + (b * BLOCK + np.arange(BLOCK)) * DT
        p, q = sampler.pose(t - 0.1)
        w = h.wrench(t, p + OFFSET, q, np.zeros((BLOCK, 3)), np.zeros((BLOCK, 3)))
        np.testing.assert_array_equal(h.last_in_contact_, in_contact(w))
        kinds += [k for k, _ in h.last_events_]
    assert kinds[:2] == ["correction_start", "correction_end"]


def test_participant_spread_scales_the_variation() -> None:
    base = HUMANS.get("rational")().params
    wide = sample_participant(base, np.random.default_rng(3))
    same = sample_participant(base.replace(participant_spread=0.0), np.random.default_rng(3))
    half = sample_participant(base.replace(participant_spread=0.5), np.random.default_rng(3))
    assert same == base.replace(participant_spread=0.0)  # spread 0: every participant is base
    for name in ("stiffness_N_m", "max_force_N", "pos_threshold_m", "force_noise_N"):
        full = getattr(wide, name) / getattr(base, name) - 1.0
        assert getattr(half, name) / getattr(base, name) - 1.0 == pytest.approx(full / 2)
    shift = wide.reaction_delay_s - base.reaction_delay_s
    assert half.reaction_delay_s - base.reaction_delay_s == pytest.approx(shift / 2)
    assert math.log2(half.beta / base.beta) == pytest.approx(math.log2(wide.beta / base.beta) / 2)
    with pytest.raises(HumanModelError, match="participant_spread"):
        base.replace(participant_spread=3.0)


def test_the_integral_part_pushes_harder_while_the_robot_resists() -> None:
    """A robot that does not yield (constant offset): a pure spring pushes with a constant
    force, a proportional-integral push grows by k_i × offset × time since the onset."""
    quiet = {"force_noise_N": 0.0, "torque_noise_Nm": 0.0, "max_force_N": 500.0, "max_push_s": 4.0}
    spring = rollout(HUMANS.get("oracle")(**quiet), 0, OFFSET, n_blocks=20)
    pi = rollout(HUMANS.get("oracle")(integral_gain_1_s=2.0, **quiet), 0, OFFSET, n_blocks=20)
    on = np.flatnonzero(np.linalg.norm(spring[:, :3], axis=1) > 0)
    assert on.size > 1000 and np.array_equal(
        on, np.flatnonzero(np.linalg.norm(pi[:, :3], axis=1) > 0)
    )
    f_spring = np.linalg.norm(spring[on, :3], axis=1)
    f_pi = np.linalg.norm(pi[on, :3], axis=1)
    early, late = on[100], on[1000]  # after the 50 ms ramp; 0.9 s later
    assert f_pi[on == early][0] == pytest.approx(f_spring[on == early][0], rel=0.25)
    growth = f_pi[on == late][0] / f_spring[on == late][0]
    assert growth == pytest.approx(1.0 + 2.0 * (late - on[0]) * DT, rel=0.15)
    assert np.array_equal(
        rollout(HUMANS.get("oracle")(integral_gain_1_s=0.0), 0, OFFSET),
        rollout(HUMANS.get("oracle")(), 0, OFFSET),
    )


def _rollout_on(path: PreferredPath, human: HumanModel, offset_m: F64, n_blocks: int = 20) -> F64:
    return rollout(human, 0, offset_m, n_blocks, path=path)


@pytest.mark.parametrize(
    ("acceptance", "offset_z_m", "pushes"),
    [
        (0.0, -0.15, True),  # wants its own path: pushes a robot that is lower, i.e. better
        (1.0, -0.15, False),  # accepts any pose no worse by its objective
        (1.0, 0.15, True),  # a higher robot is worse: pushed whatever the acceptance
        (0.5, -0.15, True),  # seen as 0.075 m, above the 0.05 m threshold
        (0.5, -0.08, False),  # seen as 0.04 m, below it
    ],
)
def test_acceptance_spares_a_robot_that_is_no_worse_by_the_objective(
    acceptance: float, offset_z_m: float, pushes: bool
) -> None:
    """The objective is the table task's (cost = EE height): lower is better."""
    base = make_path()
    path = dataclasses.replace(base, pose_cost=PoseCost(("efficiency", "table"), (1.0, 1.0)))
    human = HUMANS.get("oracle")(acceptance=acceptance)
    wrench = _rollout_on(path, human, np.array([0.0, 0.0, offset_z_m]))
    assert bool(np.abs(wrench).max() > 0.0) is pushes
    if pushes:  # toward the preferred path, as without acceptance
        assert np.sign(wrench[np.abs(wrench[:, 2]).argmax(), 2]) == -np.sign(offset_z_m)


def test_acceptance_needs_a_pose_cost() -> None:
    """Without the task's objective (collaborative tasks) acceptance changes nothing."""
    offset = np.array([0.0, 0.0, -0.15])
    with_it = _rollout_on(make_path(), HUMANS.get("oracle")(acceptance=1.0), offset)
    without = _rollout_on(make_path(), HUMANS.get("oracle")(), offset)
    assert np.array_equal(with_it, without) and np.abs(without).max() > 0.0


def test_pose_cost_is_the_per_waypoint_feature_term() -> None:
    up = np.array([[0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5)]])  # EE x-axis along world z
    level = np.array([[0.0, 0.0, 0.0, 1.0]])  # EE x-axis along world x
    pos = np.array([[LAPTOP_CENTER_WORLD_M[0] + 0.1, LAPTOP_CENTER_WORLD_M[1], 0.3]])
    cup = PoseCost(("efficiency", "cup"), (1.0, 2.0))
    assert cup(pos, up)[0] == pytest.approx(0.0, abs=1e-12)
    assert cup(pos, level)[0] == pytest.approx(2.0)
    laptop = PoseCost(("efficiency", "laptop"), (1.0, 10.0))
    assert laptop(pos, level)[0] == pytest.approx(10.0 * (KEEPOUT_RADIUS_M - 0.1))
    table = PoseCost(("efficiency", "cup", "table"), (1.0, 0.0, 3.0))
    assert table(pos, level)[0] == pytest.approx(0.9)
    with pytest.raises(TaskError, match="do not match"):
        PoseCost(("efficiency", "cup"), (1.0,))
