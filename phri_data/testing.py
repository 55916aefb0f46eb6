"""Contract checks for learner and simulated-human plug-ins (docs/plugins.md).

A plug-in author calls them on their own factory, from any test runner::

    from phri_data.testing import check_human_model, check_learner

    def test_my_learner_keeps_the_contract() -> None:
        check_learner(MyLearner, task="cup", name="mine")

    def test_my_human_keeps_the_contract() -> None:
        check_human_model(my_human, name="steady")

Every check builds fresh objects from the factory (``factory()``, no arguments: wrap settings
with `functools.partial`), runs them on synthetic inputs and raises `AssertionError` naming the
plug-in, the task and what failed. The built-in learners and humans are held to the same checks
(tests/learners/test_learner_contract.py, tests/humans/test_humans.py).

Learners (`phri_data.learners.base.Learner`) are driven as the session loop drives them, on the
interaction samples of `noisy_stream`; humans (`phri_data.humans.base.HumanModel`) by `rollout`,
open loop, with the robot on the `straight_path` (plus an offset). Nothing here imports pytest.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.humans import (
    HUMANS,
    HumanFactory,
    HumanModel,
    HumanParams,
    PathSampler,
    PreferredPath,
    human_from_params,
    in_contact,
)
from phri_data.learners.base import Learner, LearnerFactory, Observation
from phri_data.learners.context import build_learner_context
from phri_data.learners.profiles import DEFAULT_PROFILE
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS

F64 = NDArray[np.float64]

BLOCK: Final = 100
"""Physics samples per `HumanModel.wrench` call in `rollout` (100 ms at 1 kHz)."""
DT_S: Final = 1e-3
"""Physics step (s)."""
OFFSET_M: Final = (0.0, 0.15, 0.0)
"""World-frame offset (m) of the robot from the preferred path in the human checks: beyond the
trigger threshold of every preset (the largest, ``lazy``'s, is 0.1 m)."""
FORCE_RANGE_N: Final = (10.0, 40.0)
"""Largest force component (N) of a push against `OFFSET_M`: the documented 10–40 N of a
correction's start (docs/simulation.md#humans)."""


# ---------------------------------------------------------------------------- learners


def noisy_stream(
    task_name: str, seed: int, n: int = 30, scale_Nm: float = 6.0
) -> list[Observation]:
    """n interaction samples along the start–goal line of `task_name` (joint-space straight
    line, t from 1/(n+2) to (n)/(n+2) of the task's duration), with N(0, scale_Nm²) joint
    torques (7,) N·m; two of three samples are interacting."""
    task = TASKS.get(task_name)
    rng = np.random.default_rng(seed)
    start, goal = np.asarray(task.start_q_rad), np.asarray(task.goal_q_rad)
    out = []
    for i in range(n):
        s = (i + 1) / (n + 2)
        out.append(
            Observation(
                t_s=s * task.duration_s,
                q_rad=start + s * (goal - start),
                qd_rad_s=np.zeros(7),
                tau_human_Nm=rng.normal(0.0, scale_Nm, 7),
                interacting=i % 3 != 0,
                ee_pos_world_m=np.zeros(3),
                wrench_ee_N=np.zeros(6),
            )
        )
    return out


def check_learner(
    factory: LearnerFactory,
    task: str = "cup",
    *,
    name: str | None = None,
    profile: str = DEFAULT_PROFILE,
) -> None:
    """Every learner check on `task` (an objective study task: cup, table, laptop, ...), under
    the learner profile `profile`; `name`: the name the learner is registered under, which
    must be its ``name`` attribute."""
    check_learner_applies(factory, task)
    check_learner_reproducible(factory, task, profile=profile)
    check_learner_reset(factory, task, profile=profile)
    check_learner_needs_reset(factory)
    check_learner_long_session(factory, task, profile=profile)
    check_learner_state(factory, task, name=name, profile=profile)


def check_learner_applies(factory: LearnerFactory, task: str) -> None:
    """The learner says it applies to the kind of `task` (``applies_to``)."""
    learner = factory()
    kind = TASKS.get(task).kind
    if not learner.applies_to(kind):
        raise AssertionError(
            f"learner {_label(learner)}: applies_to({kind!r}) is False, so it cannot be checked "
            f"on {kind} task {task!r}; check it on a task it applies to"
        )


def check_learner_reproducible(
    factory: LearnerFactory, task: str, *, seed: int = 3, profile: str = DEFAULT_PROFILE
) -> None:
    """Two learners reset with the same seed and fed the same 40 samples end with identical θ̂
    and plan; θ̂ (F,) is finite and within [0, θ_max] of the task, the plan (W, 7) finite."""
    theta_a, plan_a, label = _run(factory, task, seed, profile)
    theta_b, plan_b, _ = _run(factory, task, seed, profile)
    where = f"learner {label} on {task!r}"
    if not (np.array_equal(theta_a, theta_b) and np.array_equal(plan_a, plan_b)):
        raise AssertionError(f"{where}: two runs with seed {seed} differ (θ̂ {theta_a}, {theta_b})")
    t = TASKS.get(task)
    if not (np.all(np.isfinite(theta_a)) and np.all(np.isfinite(plan_a))):
        raise AssertionError(f"{where}: θ̂ or plan not finite (θ̂ {theta_a})")
    if theta_a.shape != (len(t.feature_names),):
        n = len(t.feature_names)
        raise AssertionError(f"{where}: θ̂ has shape {theta_a.shape}, expected ({n},)")
    if not (plan_a.ndim == 2 and plan_a.shape[1] == 7):
        raise AssertionError(f"{where}: plan waypoints have shape {plan_a.shape}, expected (W, 7)")
    theta_max = np.asarray(t.theta_max)
    if not (np.all(theta_a >= 0.0) and np.all(theta_a <= theta_max + 1e-12)):
        raise AssertionError(f"{where}: θ̂ {theta_a} outside [0, θ_max = {theta_max}]")


def check_learner_reset(
    factory: LearnerFactory, task: str, *, profile: str = DEFAULT_PROFILE
) -> None:
    """After ``reset`` θ̂ is the task's θ0 and the plan runs from t = 0 (strictly increasing
    times) from the task's start to its goal configuration; after some samples a second
    ``reset`` with the same seed restores exactly that θ̂ and plan, and ``deformed_`` is None."""
    t = TASKS.get(task)
    learner = factory()
    where = f"learner {_label(learner)} on {task!r}"
    context = build_learner_context(t, ArmKinematics(), profile)
    learner.reset(context, np.random.default_rng(0))
    if learner.theta_ is None:
        raise AssertionError(f"{where}: theta_ is None after reset")
    theta0 = np.array(learner.theta_)
    plan0 = learner.plan()
    if not np.array_equal(theta0, np.asarray(t.theta0)):
        raise AssertionError(f"{where}: θ̂ after reset is {theta0}, not the task's θ0 {t.theta0}")
    if not (plan0.t_s[0] == 0.0 and np.all(np.diff(plan0.t_s) > 0)):
        raise AssertionError(f"{where}: initial plan times must start at 0 and increase")
    for end, q, label in ((0, t.start_q_rad, "start"), (-1, t.goal_q_rad, "goal")):
        if not np.allclose(plan0.waypoints_rad[end], q, rtol=1e-7, atol=0.0):
            raise AssertionError(f"{where}: initial plan does not end at the task's {label}")
    for obs in noisy_stream(task, 1, n=10):
        learner.observe(obs)
    learner.reset(context, np.random.default_rng(0))
    if not np.array_equal(np.asarray(learner.theta_), theta0):
        raise AssertionError(f"{where}: a second reset gives θ̂ {learner.theta_}, not {theta0}")
    if not np.array_equal(learner.plan().waypoints_rad, plan0.waypoints_rad):
        raise AssertionError(f"{where}: a second reset gives another initial plan")
    if learner.deformed_ is not None:
        raise AssertionError(f"{where}: deformed_ is not None after reset")


def check_learner_needs_reset(factory: LearnerFactory) -> None:
    """``plan()`` before ``reset`` raises `LearnerError` saying "before reset"."""
    learner = factory()
    try:
        learner.plan()
    except LearnerError as err:
        if "before reset" not in str(err):
            raise AssertionError(
                f"learner {_label(learner)}: plan() before reset raised LearnerError "
                f"{str(err)!r}, which does not say 'before reset'"
            ) from err
        return
    raise AssertionError(f"learner {_label(learner)}: plan() before reset raised no LearnerError")


def check_learner_long_session(
    factory: LearnerFactory, task: str, *, profile: str = DEFAULT_PROFILE
) -> None:
    """A full 15 s session of noisy samples (150 at 10 Hz, two thirds interacting), each
    followed by ``act``: θ̂ finite after every sample, the final plan finite with strictly
    increasing times."""
    learner = factory()
    where = f"learner {_label(learner)} on {task!r}"
    context = build_learner_context(TASKS.get(task), ArmKinematics(), profile)
    learner.reset(context, np.random.default_rng(7))
    for i, obs in enumerate(noisy_stream(task, 7, n=150)):
        learner.observe(obs)
        learner.act(obs)
        if learner.theta_ is None or not np.all(np.isfinite(learner.theta_)):
            raise AssertionError(f"{where}: θ̂ is {learner.theta_} after sample {i}")
    plan = learner.plan()
    if not (np.all(np.isfinite(plan.waypoints_rad)) and np.all(np.diff(plan.t_s) > 0)):
        raise AssertionError(f"{where}: final plan not finite or its times not increasing")


def check_learner_state(
    factory: LearnerFactory,
    task: str,
    *,
    name: str | None = None,
    profile: str = DEFAULT_PROFILE,
) -> None:
    """``state_dict()`` is JSON (no NaN) before and after reset and some samples, and
    ``plan_version_`` counts up from 1 at reset; with `name`, the learner's ``name`` is it."""
    learner = factory()
    where = f"learner {_label(learner)}"
    if name is not None and getattr(learner, "name", None) != name:
        raise AssertionError(f"{where}: its name attribute is not the registered name {name!r}")
    context = build_learner_context(TASKS.get(task), ArmKinematics(), profile)
    for stage in ("before reset", "after reset", "after 20 samples"):
        if stage == "after reset":
            learner.reset(context, np.random.default_rng(0))
            if learner.plan_version_ != 1:
                raise AssertionError(f"{where}: plan_version_ is {learner.plan_version_} at reset")
        elif stage == "after 20 samples":
            for obs in noisy_stream(task, 2, n=20):
                learner.observe(obs)
            if learner.plan_version_ < 1:
                raise AssertionError(f"{where}: plan_version_ fell to {learner.plan_version_}")
        try:
            json.dumps(learner.state_dict(), allow_nan=False)
        except (TypeError, ValueError) as err:
            raise AssertionError(f"{where}: state_dict() {stage} is not JSON: {err}") from err


def _run(factory: LearnerFactory, task: str, seed: int, profile: str) -> tuple[F64, F64, str]:
    """(θ̂ (F,), plan waypoints (W, 7), label) after reset(seed) and 40 noisy samples."""
    learner = factory()
    context = build_learner_context(TASKS.get(task), ArmKinematics(), profile)
    learner.reset(context, np.random.default_rng(seed))
    for obs in noisy_stream(task, seed, n=40):
        learner.observe(obs)
    if learner.theta_ is None:
        raise AssertionError(f"learner {_label(learner)}: theta_ is None after reset")
    return learner.theta_.copy(), learner.plan().waypoints_rad.copy(), _label(learner)


def _label(plugin: Learner | HumanModel) -> str:
    return repr(getattr(plugin, "name", type(plugin).__name__))


# ---------------------------------------------------------------------------- humans


def straight_path() -> PreferredPath:
    """A 10 s preferred path (101 samples): 0.05 m/s along world x from (0.4, 0, 0.3) m, with
    a gentle 0.05 rad/s yaw."""
    t = np.linspace(0.0, 10.0, 101)
    p = np.stack([0.4 + 0.05 * t, np.zeros_like(t), 0.3 + 0.0 * t], axis=1)
    yaw = 0.05 * t
    q = np.stack([0 * t, 0 * t, np.sin(yaw / 2), np.cos(yaw / 2)], axis=1)
    return PreferredPath(t, p, q)


def rollout(
    human: HumanModel,
    seed: int,
    offset_m: F64 | None = None,
    n_blocks: int = 40,
    t_start_s: float = 0.5,
    path: PreferredPath | None = None,
) -> F64:
    """Open loop: reset `human` on `path` (default `straight_path`) with seed `seed`, then
    `n_blocks` blocks of `BLOCK` samples from `t_start_s`, the robot on the path plus the
    constant world offset `offset_m` (3,) m, observed with the human's reaction delay.
    Returns the wrench (n_blocks·BLOCK, 6) [N, N·m]."""
    path = straight_path() if path is None else path
    sampler = PathSampler(path)
    human.reset(path, np.random.default_rng(seed))
    d = human.params.reaction_delay_s
    off = np.zeros(3) if offset_m is None else offset_m
    out = []
    for b in range(n_blocks):
        t = t_start_s + (b * BLOCK + np.arange(BLOCK)) * DT_S
        p, q = sampler.pose(t - d)
        v, w = sampler.velocity(t - d)
        out.append(human.wrench(t, p + off, q, v, w))
    return np.concatenate(out)


def check_human_model(
    factory: HumanFactory,
    name: str | None = None,
    *,
    force_range_N: tuple[float, float] = FORCE_RANGE_N,
) -> None:
    """Every human check; `name`: the name the factory is registered under (default: the
    model's own ``name``). The push-direction check is left out for a human that makes
    mistakes (``params.mistake_prob`` > 0: it may push the wrong way by design)."""
    check_human_protocol(factory, name)
    check_human_reproducible(factory)
    check_human_reset(factory)
    check_human_bounded(factory)
    check_human_quiet_on_path(factory)
    if factory().params.mistake_prob == 0:
        check_human_pushes_back(factory, force_range_N=force_range_N)
    check_human_params(factory)


def check_human_protocol(factory: HumanFactory, name: str | None = None) -> None:
    """``factory()`` is a `HumanModel` with `HumanParams`; with `name`, its ``name`` is it."""
    human = factory()
    if not isinstance(human, HumanModel):
        raise AssertionError(f"human factory {factory!r} made {human!r}, not a HumanModel")
    if not isinstance(human.params, HumanParams):
        raise AssertionError(f"human {_label(human)}: params is not a HumanParams")
    if name is not None and human.name != name:
        raise AssertionError(f"human {_label(human)}: name is not the registered name {name!r}")


def check_human_reproducible(factory: HumanFactory) -> None:
    """Two models from the factory, same seed, same offset robot: identical wrenches."""
    a = rollout(factory(), 3, np.array(OFFSET_M))
    human = factory()
    if not np.array_equal(a, rollout(human, 3, np.array(OFFSET_M))):
        raise AssertionError(f"human {_label(human)}: two models with seed 3 push differently")


def check_human_reset(factory: HumanFactory) -> None:
    """The same model rolled out twice (``reset`` in between) pushes identically."""
    human = factory()
    a = rollout(human, 5, np.array(OFFSET_M))
    if not np.array_equal(a, rollout(human, 5, np.array(OFFSET_M))):
        raise AssertionError(f"human {_label(human)}: reset does not clear its state")


def check_human_bounded(factory: HumanFactory) -> None:
    """A robot 15 cm off the path for 4 s: wrench (4000, 6) float64, finite, force norm ≤
    ``max_force_N``, torque norm ≤ ``max_torque_Nm``, and the human pushes at some point."""
    human = factory()
    where = f"human {_label(human)}"
    w = rollout(human, 1, np.array(OFFSET_M))
    if w.shape != (40 * BLOCK, 6) or w.dtype != np.float64:
        raise AssertionError(f"{where}: wrench is {w.dtype} {w.shape}, expected float64 (N, 6)")
    if not np.all(np.isfinite(w)):
        raise AssertionError(f"{where}: wrench not finite")
    prm = human.params
    force = np.linalg.norm(w[:, :3], axis=1).max()
    torque = np.linalg.norm(w[:, 3:], axis=1).max()
    if force > prm.max_force_N * (1 + 1e-12) or torque > prm.max_torque_Nm * (1 + 1e-12):
        raise AssertionError(
            f"{where}: |F| up to {force} N, |τ| up to {torque} N·m, above max_force_N "
            f"{prm.max_force_N} / max_torque_Nm {prm.max_torque_Nm}"
        )
    if not in_contact(w).any():
        raise AssertionError(f"{where}: a 15 cm deviation must trigger a push")


def check_human_quiet_on_path(factory: HumanFactory) -> None:
    """A robot exactly on the preferred path for 6 s gets exactly zero wrench."""
    human = factory()
    if np.any(rollout(human, 2, None, n_blocks=60)):
        raise AssertionError(f"human {_label(human)}: pushes a robot that is on its path")


def check_human_pushes_back(
    factory: HumanFactory, *, force_range_N: tuple[float, float] = FORCE_RANGE_N
) -> None:
    """Against a robot 15 cm off the path the push points back toward the path (mean > 5 N
    along it) with its largest component in `force_range_N`; for a human that never makes
    mistakes (``mistake_prob`` 0)."""
    human = factory()
    where = f"human {_label(human)}"
    if human.params.mistake_prob > 0:
        raise AssertionError(f"{where}: mistake_prob > 0; the push direction is not checked")
    offset = np.array(OFFSET_M)
    w = rollout(human, 4, offset, n_blocks=20)
    mask = in_contact(w)
    direction = -offset / np.linalg.norm(offset)  # from the robot back to the path
    along = w[mask, :3] @ direction
    if not along.mean() > 5.0:
        raise AssertionError(f"{where}: mean push toward the path {along.mean()} N, not > 5 N")
    low, high = force_range_N
    peak = np.abs(w[mask, :3]).max()
    if not low <= peak <= high + 1e-9:
        raise AssertionError(f"{where}: largest push component {peak} N outside {force_range_N}")


def check_human_params(factory: HumanFactory) -> None:
    """``params_dict()`` is JSON (no NaN) with every `HumanParams` field plus ``model`` (the
    model's name); the factory called with those values (and, when the name is registered,
    `human_from_params`) re-creates a model with the same name and parameters that pushes
    identically."""
    human = factory()
    where = f"human {_label(human)}"
    d = human.params_dict()
    try:
        text = json.dumps(d, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"{where}: params_dict() is not JSON: {err}") from err
    fields = {f.name for f in dataclasses.fields(HumanParams)}
    if set(d) != fields | {"model"}:
        raise AssertionError(
            f"{where}: params_dict() keys differ from the HumanParams fields + 'model': "
            f"missing {sorted(fields | {'model'} - set(d))}, extra {sorted(set(d) - fields)}"
        )
    if d["model"] != human.name:
        raise AssertionError(f"{where}: params_dict()['model'] is {d['model']!r}, not its name")
    loaded = json.loads(text)
    makers: list[tuple[str, Callable[[], HumanModel]]] = [
        ("the factory", lambda: factory(**{k: v for k, v in loaded.items() if k != "model"}))
    ]
    if human.name in HUMANS:
        makers.append(("human_from_params", lambda: human_from_params(loaded)))
    reference = rollout(human, 9, np.array(OFFSET_M))
    for how, make in makers:
        again = make()
        if again.name != human.name or again.params != human.params:
            raise AssertionError(f"{where}: {how} re-creates {_label(again)} with other params")
        if not np.array_equal(reference, rollout(again, 9, np.array(OFFSET_M))):
            raise AssertionError(f"{where}: the model {how} re-creates pushes differently")
