"""The iLQR-MPC guidance (`phri_data.planning.mpc`) and the `mpc` / `mpc-gp-q` learners."""

from __future__ import annotations

import dataclasses
import importlib
import json

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from phri_data.errors import LearnerError, PlanningError
from phri_data.learners import LEARNER_SUMMARIES, LEARNERS, Observation
from phri_data.learners.context import build_learner_context
from phri_data.learners.factory import learner_settings
from phri_data.learners.rl.agent import GPQSettings
from phri_data.learners.rl.mpc_curve import model_iteration_curve
from phri_data.learners.rl.mpc_gp_q import MPCGPQLearner, MPCGuidedAgent, MPCLearner
from phri_data.planning.mpc import ImpedanceModel, ImpedanceMPC, MPCWeights
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, CollaborativeTask
from phri_data.tasks.collaborative import impedance_step

KIN = ArmKinematics()
FAST = {"pretrain_episodes": "3"}
"""Pre-training kept short where its length does not matter."""


def _task(name: str) -> CollaborativeTask:
    task = TASKS.get(name)
    assert isinstance(task, CollaborativeTask)
    return task


def _dare_gain(model: ImpedanceModel, w: MPCWeights) -> np.ndarray:
    """The infinite-horizon discrete LQR gain K (3, 6), a_r = −K [p − x_d, v], of the stage
    cost (p − x_d)ᵀQ₁(p − x_d) + vᵀQ₂v + a_rᵀR₁a_r."""
    q = np.diag([w.q_pos] * 3 + [w.q_vel] * 3)
    r = w.r_robot * np.eye(3)
    p = solve_discrete_are(model.f_z, model.f_r, q, r)
    b = model.f_r
    gain: np.ndarray = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ model.f_z)
    return gain


def _stream(task: CollaborativeTask, n: int, seed: int) -> list[Observation]:
    """n interaction samples near the start configuration with random human wrenches."""
    rng = np.random.default_rng(seed)
    start = np.asarray(task.start_q_rad, dtype=np.float64)
    out = []
    for k in range(n):
        q = start + rng.normal(0.0, 0.05, 7)
        out.append(
            Observation(
                t_s=task.rl_dt_s * (k + 1),
                q_rad=q,
                qd_rad_s=rng.normal(0.0, 0.1, 7),
                tau_human_Nm=rng.normal(0.0, 2.0, 7),
                interacting=True,
                ee_pos_world_m=KIN.ee_position(q),
                wrench_ee_N=np.concatenate([rng.normal(0.0, 10.0, 3), np.zeros(3)]),
            )
        )
    return out


def _gp_bytes(agent: MPCGuidedAgent | None) -> bytes:
    """The GP's dictionary, weights and matrices, to the byte."""
    assert agent is not None
    gp = agent.gp
    m = gp.size_
    parts = (gp._x[:m], gp._alpha[:m], gp._c[:m, :m], gp._q[:m, :m])
    return b"".join(np.ascontiguousarray(a).tobytes() for a in parts) + bytes([m])


def _make(name: str, task: str, seed: int, episode: int = 0, **params: str) -> MPCLearner:
    learner = LEARNERS.get(name)(**params)
    assert isinstance(learner, MPCLearner)
    context = dataclasses.replace(build_learner_context(_task(task), KIN), episode=episode)
    learner.reset(context, np.random.default_rng(seed))
    return learner


def test_model_is_the_tasks_exact_zero_order_hold_step() -> None:
    task = _task("reach")
    model = ImpedanceModel.of_task(task)
    rng = np.random.default_rng(0)
    for _ in range(5):
        z, a_r, a_h = rng.normal(0.0, 1.0, 6), rng.normal(0.0, 10.0, 3), rng.normal(0.0, 10.0, 3)
        expected = impedance_step(z, a_r + a_h, task.mass_kg, task.damping_Ns_per_m, task.rl_dt_s)
        np.testing.assert_allclose(model.step(z, a_r, a_h), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(model.f_r, model.f_h)


def test_ilqr_on_the_linear_model_is_the_discrete_lqr_solution() -> None:
    """Over a long horizon (30 s, 300 steps: far longer than the closed loop's settling) the
    first node's feedback gain and first action from several states equal scipy's
    infinite-horizon Riccati solution to 1e-6 (forces well inside the ±30 N limit)."""
    task = _task("reach")
    mpc = ImpedanceMPC.for_task(task, horizon=300)
    gain = _dare_gain(mpc.model, mpc.weights)
    goal = np.asarray(task.goal_pos_world_m)
    rng = np.random.default_rng(1)
    for _ in range(4):
        error = np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.2, 0.2, 3)])
        mpc.reset()
        sol = mpc.solve(np.concatenate([goal, np.zeros(3)]) + error, np.zeros(3))
        assert np.max(np.abs(sol.a_r_N)) < 0.5 * task.max_robot_force_N
        np.testing.assert_allclose(sol.gains[0], gain, rtol=0, atol=1e-6)
        np.testing.assert_allclose(sol.a_r_N[0], -gain @ error, rtol=0, atol=1e-6)
        np.testing.assert_allclose(sol.g_N, sol.a_r_N[0], rtol=0, atol=0)  # no human: g = a_r
        assert sol.iterations == 1  # linear-quadratic: one iLQR iteration is exact


def test_held_human_force_is_the_affine_lqr_solution() -> None:
    """With â_h held over the horizon the first action is that of the finite-horizon affine
    Riccati recursion (numpy), and g − â_h is the robot's share."""
    task = _task("reach")
    mpc = ImpedanceMPC.for_task(task, horizon=40)
    m, w = mpc.model, mpc.weights
    q = np.diag([w.q_pos] * 3 + [w.q_vel] * 3)
    r = w.r_robot * np.eye(3)
    a_h = np.array([-6.0, 2.0, 4.0])
    drift = m.f_h @ a_h
    p, s = w.terminal_scale * q, np.zeros(6)  # value V(e) = eᵀPe + 2sᵀe + const
    for _ in range(40):
        b = m.f_r
        h = r + b.T @ p @ b
        gain = np.linalg.solve(h, b.T @ p @ m.f_z)
        ff = np.linalg.solve(h, b.T @ (p @ drift + s))
        s = m.f_z.T @ (p @ (drift - b @ ff) + s)
        p = q + m.f_z.T @ p @ (m.f_z - b @ gain)
    error = np.array([0.2, -0.1, 0.05, 0.0, 0.1, 0.0])
    goal = np.asarray(task.goal_pos_world_m)
    sol = mpc.solve(np.concatenate([goal, np.zeros(3)]) + error, a_h)
    np.testing.assert_allclose(sol.a_r_N[0], -gain @ error - ff, rtol=0, atol=1e-6)
    np.testing.assert_allclose(sol.g_N - a_h, sol.a_r_N[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("task_name", ["reach", "transport"])
def test_guidance_drives_the_model_to_the_goal_with_no_human(task_name: str) -> None:
    task = _task(task_name)
    mpc = ImpedanceMPC.for_task(task)
    goal = np.asarray(task.goal_pos_world_m)
    state = task.initial_state()
    d0 = float(np.linalg.norm(state[:3] - goal))
    dists = []
    for _ in range(task.n_steps):
        g = mpc.solve(state, np.zeros(3)).g_N
        assert np.all(np.abs(g) <= task.max_robot_force_N + 1e-9)
        state = task.step(state, g, np.zeros(3))
        dists.append(float(np.linalg.norm(state[:3] - goal)))
    assert dists[len(dists) // 2] < 0.25 * d0  # well on the way by half time
    assert dists[-1] < 0.02  # within 2 cm (tolerance 5 cm) at the end
    assert np.linalg.norm(state[3:]) < 0.05  # and nearly at rest


def test_bound_is_centred_on_g_minus_the_predicted_human_force() -> None:
    task = _task("reach")
    agent = MPCGuidedAgent(
        GPQSettings(max_force_N=task.max_robot_force_N, learner="mpc-gp-q", beta=0.02),
        ImpedanceMPC.for_task(task),
        xi_r_N=3.0,
    )
    agent.reset(np.random.default_rng(0))
    state, a_h = task.initial_state(), np.zeros(3)
    checked = 0
    for k in range(40):
        a_r = agent.step(state, a_h, 0.0)
        lo, hi = agent.last_bound_
        assert agent.g_ is not None
        centre = agent.g_ - agent.last_prediction_[0]
        inside = np.abs(centre) + 3.0 < task.max_robot_force_N  # not cut by the force limit
        np.testing.assert_allclose(((lo + hi) / 2)[inside], centre[inside], atol=1e-9)
        np.testing.assert_allclose(((hi - lo) / 2)[inside], 3.0, atol=1e-9)
        assert np.all(a_r >= lo - 1e-9) and np.all(a_r <= hi + 1e-9)
        checked += int(inside.sum())
        a_h = task.human_force(state, k * task.rl_dt_s)
        state = task.step(state, a_r, a_h)
    assert checked > 60


def test_reward_is_minus_the_state_cost_plus_the_human_force_along_g() -> None:
    """Reward form of the issue's cost r = r_t − β r_h: R = −r_t + β η a_h·g/‖g‖."""
    task = _task("reach")
    w = MPCWeights()
    agent = MPCGuidedAgent(
        GPQSettings(beta=0.02), ImpedanceMPC.for_task(task, w), xi_r_N=5.0, eta=2.0
    )
    agent.reset(np.random.default_rng(0))
    goal = np.asarray(task.goal_pos_world_m)
    state = np.concatenate([goal + np.array([0.3, 0.0, -0.4]), [0.1, 0.0, 0.0]])
    r_t = w.q_pos * 0.25 + w.q_vel * 0.01
    agent._g_prev = np.array([0.0, 0.0, -4.0])  # the guidance the last action was chosen under
    along = agent._reward(state, np.array([5.0, 1.0, -3.0]), -123.0)  # r_task is not used
    assert along == pytest.approx(-r_t + 0.02 * 2.0 * 3.0, abs=1e-12)
    against = agent._reward(state, np.array([0.0, 0.0, 3.0]), 0.0)
    assert against == pytest.approx(-r_t - 0.02 * 2.0 * 3.0, abs=1e-12)
    agent._g_prev = np.zeros(3)  # no direction: no human term
    assert agent._reward(state, np.array([0.0, 0.0, 3.0]), 0.0) == pytest.approx(-r_t)


def test_pretraining_is_reproducible_to_the_byte() -> None:
    a = _make("mpc-gp-q", "reach", 5, **FAST)
    b = _make("mpc-gp-q", "reach", 5, **FAST)
    c = _make("mpc-gp-q", "reach", 6, **FAST)
    assert a.agent_ is not None and b.agent_ is not None and c.agent_ is not None
    assert a.pretrain_ is not None and a.pretrain_ == b.pretrain_
    assert 2 <= a.pretrain_.episodes <= 3 and a.agent_.gp.size_ > 10
    assert isinstance(a.agent_, MPCGuidedAgent) and isinstance(b.agent_, MPCGuidedAgent)
    assert isinstance(c.agent_, MPCGuidedAgent)
    assert _gp_bytes(a.agent_) == _gp_bytes(b.agent_)
    assert a.agent_.reward_mean_ == b.agent_.reward_mean_
    assert _gp_bytes(a.agent_) != _gp_bytes(c.agent_)
    # the pre-trained agent brings the model to the goal (tolerance 5 cm, with a margin)
    assert max(a.pretrain_.final_distance_m) < 0.05


def test_pretraining_stops_when_q_converges() -> None:
    learner = _make("mpc-gp-q", "reach", 0, pretrain_episodes="30", pretrain_tol="0.2")
    result = learner.pretrain_
    assert result is not None and result.converged and result.episodes < 30
    assert len(result.q_change) == result.episodes - 1
    learner = _make("mpc-gp-q", "reach", 0, pretrain_episodes="3", pretrain_tol="1e-9")
    assert learner.pretrain_ is not None and not learner.pretrain_.converged
    assert learner.pretrain_.episodes == 3


def test_later_episodes_keep_the_q_function_episode_0_forgets() -> None:
    task = _task("reach")
    learner = _make("mpc-gp-q", "reach", 3, **FAST)
    agent, pre = learner.agent_, learner.pretrain_
    assert isinstance(agent, MPCGuidedAgent)
    for obs in _stream(task, 10, 1):
        learner.observe(obs)
    learnt = _gp_bytes(agent)
    n_updates = agent.gp.n_updates_
    context = build_learner_context(task, KIN)
    learner.reset(dataclasses.replace(context, episode=1), np.random.default_rng(4))
    assert learner.agent_ is agent and learner.pretrain_ is pre  # no new pre-training
    assert _gp_bytes(agent) == learnt and agent.gp.n_updates_ == n_updates
    assert agent._z_prev is None and agent.g_ is None  # a new episode: nothing to bootstrap
    assert learner.plan_version_ == 1 and learner.episode_ == 1
    for obs in _stream(task, 5, 2):
        learner.observe(obs)
    assert agent.gp.n_updates_ == n_updates + 4
    # episode 0 forgets: the same as a fresh learner with the same seed
    learner.reset(context, np.random.default_rng(3))
    fresh = _make("mpc-gp-q", "reach", 3, **FAST)
    assert learner.agent_ is not agent and learner.agent_ is not None
    assert isinstance(fresh.agent_, MPCGuidedAgent) and isinstance(learner.agent_, MPCGuidedAgent)
    assert _gp_bytes(learner.agent_) == _gp_bytes(fresh.agent_)
    stream = _stream(task, 8, 9)
    a1 = [learner.act(o) for o in stream]
    a2 = [fresh.act(o) for o in stream]
    np.testing.assert_array_equal(np.array(a1), np.array(a2))


def test_mpc_alone_acts_the_mpc_force_learns_nothing_and_draws_nothing() -> None:
    task = _task("transport")
    stream = _stream(task, 12, 3)
    runs = []
    for seed in (0, 1):
        learner = _make("mpc", "transport", seed)
        agent = learner.agent_
        assert isinstance(agent, MPCGuidedAgent) and not agent.learn
        actions = []
        for obs in stream:
            action = learner.act(obs)
            assert action is not None and agent.g_ is not None
            np.testing.assert_allclose(action, agent.g_ - agent.last_prediction_[0], atol=1e-9)
            actions.append(action)
        assert agent.gp.size_ == 0 and learner.pretrain_ is None
        assert learner.theta_ is not None and list(learner.theta_) == [1.0, 0.0]
        json.dumps(learner.state_dict())
        runs.append(np.array(actions))
    np.testing.assert_array_equal(runs[0], runs[1])  # the generator is not used


def test_registered_collaborative_only_and_parameters_checked() -> None:
    for name in ("mpc", "mpc-gp-q"):
        assert name in LEARNERS and name in LEARNER_SUMMARIES
        learner = LEARNERS.get(name)()
        assert learner.applies_to("collaborative") and not learner.applies_to("objective")
        with pytest.raises(LearnerError, match="before reset"):
            learner.plan()
        with pytest.raises(LearnerError, match="collaborative tasks only"):
            learner.reset(build_learner_context(TASKS.get("cup"), KIN), np.random.default_rng(0))
    keys = set(learner_settings("mpc-gp-q"))
    assert {"horizon", "q_pos", "xi_r_N", "eta", "beta", "pretrain_episodes", "gamma"} <= keys
    assert "alpha" not in keys and "combine" not in keys
    assert "xi_r_N" not in learner_settings("mpc") and "gamma" not in learner_settings("mpc")
    bad = [
        ("mpc", {"horizon": "0"}, "horizon"),
        ("mpc", {"q_pos": "-1"}, "q_pos"),
        ("mpc", {"r_robot": "nan"}, "r_robot"),
        ("mpc", {"gamma": "0.5"}, "gamma"),
        ("mpc-gp-q", {"xi_r_N": "0"}, "xi_r_N"),
        ("mpc-gp-q", {"pretrain_episodes": "0"}, "pretrain_episodes"),
        ("mpc-gp-q", {"pretrain_tol": "2"}, "pretrain_tol"),
        ("mpc-gp-q", {"beta": "5"}, "beta"),
        ("mpc-gp-q", {"combine": "control-sharing"}, "combine"),
    ]
    for name, params, word in bad:
        with pytest.raises(LearnerError, match=word):
            LEARNERS.get(name)(**params)


def test_missing_crocoddyl_is_one_line_naming_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.import_module

    def no_crocoddyl(name: str, package: str | None = None) -> object:
        if name == "crocoddyl":
            raise ImportError("No module named 'crocoddyl'")
        return real(name, package)

    monkeypatch.setattr(importlib, "import_module", no_crocoddyl)
    learner = MPCGPQLearner()  # building the learner needs no crocoddyl
    with pytest.raises(PlanningError, match=r'pip install "phri-data\[mpc\]"') as err:
        learner.reset(build_learner_context(_task("reach"), KIN), np.random.default_rng(0))
    assert "\n" not in str(err.value)


def test_model_iteration_curve_shapes_and_mpc_reaches_the_goal() -> None:
    curves = model_iteration_curve(
        "reach", 2, seed=0, params={"mpc-gp-q": {"pretrain_episodes": "3"}}
    )
    assert set(curves) == {"mpc", "gp-q", "mpc-gp-q"}
    for curve in curves.values():
        assert curve.shape == (2,) and np.all(np.isfinite(curve)) and np.all(curve >= 0)
        assert np.all(curve < 0.2)  # every learner ends far nearer the goal than it started
    assert np.all(curves["mpc"] < 0.03)
    with pytest.raises(LearnerError, match="cup"):
        model_iteration_curve("cup", 2)
    with pytest.raises(LearnerError, match="iterations"):
        model_iteration_curve("reach", 0)


def test_closed_loop_reach_ends_near_the_goal_and_nearer_than_gp_q() -> None:
    """MuJoCo arm, `rational` human, 8 s reach sessions on three seeds: mpc-gp-q ends within a
    fifth of the start distance on each (seen: 0.035–0.072 of it) and on average nearer than
    gp-q without the guidance (seen: 0.055 vs 0.114). (`none`, whose θ0 plan is at the goal
    after 0.5 s, ended at 0.068 on these seeds: the guidance does not beat it in closed loop.)"""
    from phri_data.recorders.config import RecordConfig
    from phri_data.recorders.session import run_session

    def final_distance(learner: str, seed: int) -> float:
        config = RecordConfig(
            task="reach", learner=learner, human="rational", seed=seed
        ).session_configs()[0]
        run = run_session(config, None)
        assert len(run.trace.sample_t_ns) == _task("reach").n_steps
        goal = np.asarray(run.setup.task.goal_pos_world_m)
        start = run.setup.kinematics.ee_position(run.setup.start_q)
        end = run.setup.kinematics.ee_position(run.q_final)
        return float(np.linalg.norm(end - goal) / np.linalg.norm(start - goal))

    guided = [final_distance("mpc-gp-q", seed) for seed in (0, 1, 2)]
    plain = [final_distance("gp-q", seed) for seed in (0, 1, 2)]
    assert max(guided) < 0.2
    assert np.mean(guided) < 0.75 * np.mean(plain)
