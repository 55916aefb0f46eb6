"""The Boltzmann-rational spring-damper human (docs/simulation.md); every preset is this class.

Per physics sample t (inputs are the EE state observed at t - d, d = reaction_delay_s):

1. Reference. ``reference="time"``: s = t - d, the preferred pose the robot should have had when
   it was observed; ``"nearest"``: s = time of the nearest point of the preferred position path
   (searched within ±nearest_window_s of t - d). Errors: e_p = |p_pref(s) - p| (m),
   e_r = |rotvec(R_pref(s) Rᵀ)| (rad).
2. Hysteresis. Idle → correcting when e_p > θ_p·S or e_r > θ_r·S (θ = thresholds, S = fatigue
   threshold scale) and the refractory pause is over. Correcting → idle when both e_p and e_r
   are below release_ratio · θ · S_onset, or after max_push_s; then refractory_s of pause.
3. Choice at onset (Boltzmann rationality). Candidates c = (τ_j, g_k): target look-ahead
   τ_j ∈ linspace(0, max_lookahead_s, n_lookahead) along the preferred path and gain multiplier
   g_k ∈ linspace(1 - gain_spread, 1 + gain_spread, n_gain_levels). The candidate's initial
   push F_c = clip(g_k G K_p (p_pref(s+τ_j) - p), F_max) (torque likewise, G = fatigue gain)
   moves the robot, in the human's internal model, by δ_c = assumed_compliance · F_c. With the
   robot extrapolated at constant velocity, p̂(τ) = p + v τ, the deviation over the window is
   D(δ) = mean_j |p_pref(s+τ_j) - p̂(τ_j) - δ| (rotation: small-angle analogue with ω). Score
        score_c = (D(0) - D(δ_c))/θ_p + (D_r(0) - D_r(δ_rc))/θ_r
                  - effort_weight · (|F_c|/F_max + |τ_c|/τ_max)        (dimensionless),
   and c is drawn with P(c) = exp(β (score_c - max score)) / Σ exp(...). β = 0 is uniform;
   as β → ∞ P(c) tends to uniform over the best-scoring candidate(s) (with the oracle's β = 1e4
   a candidate 1e-3 below the best has relative probability e^-10). One uniform draw picks c
   by inverse CDF, a second decides the mistake: with probability mistake_prob the correction
   is a *mistake*: the spring pulls toward the mirrored target p - (target - p).
4. Push, for every sample of the correction, toward the moving target s + τ_c:
        F = σ g G K_p (e_p + k_i ∫ e_p dt) + g G D_p (v_pref(s+τ) - v) + n_F,   |F| ≤ F_max
        τ = σ g G K_r (e_r + k_i ∫ e_r dt) + g G D_r (ω_pref(s+τ) - ω) + n_τ, |τ| ≤ τ_max
   with e_p = p_pref(s+τ) - p and e_r = rotvec(R_pref(s+τ) Rᵀ); the integral runs from the
   correction's onset (k_i = integral_gain_1_s, 0 by default: a pure spring): a person who
   meets resistance pushes harder the longer it lasts.
   (σ = -1 for a mistake, else +1; damping acts on the velocity relative to the moving target,
   i.e. it is -D v for a resting target). n is first-order low-pass Gaussian noise
   with stationary std force_noise_N / torque_noise_Nm and correlation time noise_corr_s. The
   wrench is scaled by an envelope that ramps 0↔1 linearly over ramp_s at onset and release
   (during the ramp-down the last correction's target is kept). Outside contact it is exactly 0.
5. Fatigue, after each onset: G ← max(fatigue_floor, G (1 - fatigue_rate)),
   S ← S (1 + threshold_growth): later pushes are weaker and start later.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lfilter

from phri_data.errors import HumanModelError
from phri_data.humans.base import check_ee_block
from phri_data.humans.params import HumanParams
from phri_data.humans.path import PathSampler, PreferredPath
from phri_data.robot.rotations import rotation_error, rotvec_between

F64 = NDArray[np.float64]


def _clip_norm(x: F64, limit: float) -> F64:
    """Rows of x (..., 3) scaled down to norm <= limit."""
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    out: F64 = x * np.minimum(1.0, limit / np.maximum(n, 1e-300))
    return out


def _first(mask: NDArray[np.bool_]) -> int:
    """Index of the first True in mask, or -1."""
    j = int(np.argmax(mask)) if mask.size else 0
    return j if mask.size and mask[j] else -1


NEAREST_EVERY = 10
"""With reference="nearest", the nearest path point is searched every this many samples."""


class RationalHuman:
    """Spring-damper human with hysteresis, Boltzmann choice, noise, mistakes and fatigue.

    Learned / session state ends in ``_`` and is cleared by `reset`. After each `wrench` call,
    ``last_in_contact_`` (N,) bool is the contact mask of that block and ``last_events_`` lists
    ``(kind, t_s)`` with kind "correction_start" / "correction_end"; ``corrections_`` holds one
    dict per correction of the session (onset time, chosen look-ahead and gain, mistake flag).
    """

    def __init__(self, params: HumanParams | None = None, *, name: str = "rational") -> None:
        if params is not None and not isinstance(params, HumanParams):
            raise HumanModelError(f"params must be a HumanParams, got {type(params).__name__}")
        self.name = name
        self.params = params if params is not None else HumanParams()
        p = self.params
        self._taus = np.linspace(0.0, p.max_lookahead_s, p.n_lookahead)
        self._gains = np.linspace(1.0 - p.gain_spread, 1.0 + p.gain_spread, p.n_gain_levels)
        if p.n_gain_levels == 1:
            self._gains = np.ones(1)
        self._noise_scale = np.array([p.force_noise_N] * 3 + [p.torque_noise_Nm] * 3)
        self._k6 = np.array([p.stiffness_N_m] * 3 + [p.rot_stiffness_Nm_rad] * 3)
        self._d6 = np.array([p.damping_N_s_m] * 3 + [p.rot_damping_Nm_s_rad] * 3)
        self._limits = np.array([p.max_force_N, p.max_torque_Nm])
        self._apow: tuple[tuple[int, float], F64] = ((0, 0.0), np.ones((0, 1)))
        self._pick_cache: tuple[int, NDArray[np.intp], NDArray[np.intp]] = (
            -1,
            np.zeros(0, np.intp),
            np.zeros(0, np.intp),
        )
        self._sampler: PathSampler | None = None
        self._rng: np.random.Generator | None = None
        self._clear()

    def params_dict(self) -> dict[str, float | int | str]:
        """Every parameter plus ``"model"``: the registry name (JSON-able)."""
        return {"model": self.name, **self.params.to_dict()}

    def _clear(self) -> None:
        self.active_ = False
        self.onset_t_ = -math.inf
        self.refractory_until_ = -math.inf
        self.gain_scale_ = 1.0
        self.threshold_scale_ = 1.0
        self.n_corrections_ = 0
        self.envelope_ = 0.0
        self.last_t_: float | None = None
        self.corrections_: list[dict[str, float | int | str]] = []
        self.last_in_contact_ = np.zeros(0, dtype=bool)
        self.last_events_: list[tuple[str, float]] = []
        # current / last correction: look-ahead (s), total gain, sign, release threshold scale
        self._choice = (0.0, 0.0, 1.0)
        self._release_scale = 1.0
        self._noise_y = np.zeros(6)
        self._integral = np.zeros(6)  # ∫ spring displacement dt since the last onset [m·s, rad·s]

    def reset(self, preferred: PreferredPath, rng: np.random.Generator) -> None:
        """Start a session on `preferred`; clears every state; `rng` drives all randomness."""
        if not isinstance(preferred, PreferredPath):
            raise HumanModelError(f"preferred must be a PreferredPath, got {type(preferred)}")
        if not isinstance(rng, np.random.Generator):
            raise HumanModelError(f"rng must be a numpy.random.Generator, got {type(rng)}")
        self._sampler = PathSampler(preferred)
        self._rng = rng
        self._clear()
        self._noise_y = rng.standard_normal(6)  # stationary start of the unit noise process

    # ------------------------------------------------------------------ per-block entry point
    def wrench(
        self,
        t_s: ArrayLike,
        ee_pos_world_m: ArrayLike,
        ee_quat_world_xyzw: ArrayLike,
        ee_vel_world_m_s: ArrayLike,
        ee_angvel_world_rad_s: ArrayLike,
    ) -> F64:
        """Wrench (N, 6) [Fx, Fy, Fz (N), τx, τy, τz (N·m)], world axes, at times t_s (N,).

        The EE states (positions (N, 3) m, quaternions (N, 4) xyzw, velocities (N, 3) m/s,
        angular velocities (N, 3) rad/s, world frame) are those observed at t_s - delay.
        """
        sampler, rng = self._require_reset()
        t, p, q, v, w = check_ee_block(
            t_s, ee_pos_world_m, ee_quat_world_xyzw, ee_vel_world_m_s, ee_angvel_world_rad_s
        )
        n = t.shape[0]
        if self.last_t_ is not None and n and t[0] <= self.last_t_:
            raise HumanModelError(
                f"t_s[0]={t[0]!r} does not follow the previous block (last t={self.last_t_!r})"
            )
        self.last_events_ = []
        if n == 0:
            self.last_in_contact_ = np.zeros(0, dtype=bool)
            return np.zeros((0, 6))
        prm = self.params
        s = t - prm.reaction_delay_s
        if prm.reference == "nearest":
            # the nearest path point is perceived every NEAREST_EVERY samples (100 Hz at the
            # 1 kHz physics rate) and interpolated in between
            win = prm.nearest_window_s
            picks, samples = self._picks(n)
            s_pick = sampler.nearest_time(p[picks], float(s[0]) - win, float(s[-1]) + win)
            s = np.interp(samples, picks, s_pick) if picks.size < n else s_pick
        rows, u = sampler.lookup(s)
        p_ref, q_ref = sampler.pose_of(rows, u)
        d_ref = p_ref - p
        e_pos = np.sqrt(np.einsum("ij,ij->i", d_ref, d_ref))
        # rotation angle between q_ref and q: 2 acos |<q_ref, q>|
        e_rot = 2.0 * np.arccos(np.minimum(np.abs(np.einsum("ij,ij->i", q_ref, q)), 1.0))
        cost = sampler.path.pose_cost
        if prm.acceptance > 0.0 and cost is not None:
            seen = np.where(cost(p, q) <= cost(p_ref, q_ref), 1.0 - prm.acceptance, 1.0)
            e_pos, e_rot = e_pos * seen, e_rot * seen
        prev_t = self.last_t_ if self.last_t_ is not None else float(t[0]) - 1e-3
        self.last_t_ = float(t[-1])
        act, changes = self._hysteresis(t, s, p, q, v, w, e_pos, e_rot, rng)
        if self.envelope_ == 0.0 and not act.any():  # idle block: exactly zero
            self.last_in_contact_ = act
            return np.zeros((n, 6))
        dt = np.empty(n)
        dt[0] = t[0] - prev_t
        np.subtract(t[1:], t[:-1], out=dt[1:])
        env = self._envelope(act, dt)
        mask = env > 0.0
        self.last_in_contact_ = mask
        out = np.zeros((n, 6))
        full = bool(mask.all())
        if not full and not mask.any():
            return out
        sel: slice | NDArray[np.intp] = slice(None) if full else np.flatnonzero(mask)
        s_c, vw = s[sel], np.concatenate([v[sel], w[sel]], axis=1)
        n_c = s_c.shape[0]
        gain: float | F64
        sign: float | F64
        if len(changes) == 1:  # one correction choice for the whole block
            tau, gain, sign = changes[0][1]
            if tau == 0.0:  # target = the reference pose already looked up
                r_p, r_q, r_rows, t_c = p_ref[sel], q_ref[sel], rows[sel], s_c
            else:
                t_c = s_c + tau
                r_rows, r_u = sampler.lookup(t_c)
                r_p, r_q = sampler.pose_of(r_rows, r_u)
        else:  # per-sample choice, carried forward from each onset
            ch = np.empty((n, 3))
            for k, (i0, c) in enumerate(changes):
                ch[i0 : changes[k + 1][0] if k + 1 < len(changes) else n] = c
            tau_i, gain_i, sign_i = ch[sel].T
            t_c = s_c + tau_i
            r_rows, r_u = sampler.lookup(t_c)
            r_p, r_q = sampler.pose_of(r_rows, r_u)
            gain, sign = gain_i[:, None], sign_i[:, None]
        err = np.empty((n_c, 6))  # spring displacement [m, rad] toward the target
        np.subtract(r_p, p[sel], out=err[:, :3])
        err[:, 3:] = rotvec_between(r_q, q[sel])
        if prm.integral_gain_1_s > 0.0:
            err += prm.integral_gain_1_s * self._integrate(err, dt[sel], sel, changes, n)
        wr = (sign * gain) * (self._k6 * err) + gain * (
            self._d6 * (sampler.velocity_of(t_c, r_rows) - vw)
        )
        wr += self._noise(n_c, float(np.add.reduce(dt) / n), rng)  # dt.mean(), bit for bit
        # bound |F| <= max_force_N and |τ| <= max_torque_Nm, then apply the contact envelope
        wr3 = wr.reshape(n_c, 2, 3)
        norms = np.sqrt(np.einsum("nij,nij->ni", wr3, wr3))
        scale = np.minimum(1.0, self._limits / np.maximum(norms, 1e-300))
        wr3 *= (scale * env[sel, None])[:, :, None]
        out[sel] = wr
        return out

    # ------------------------------------------------------------------ internals
    def _picks(self, n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The samples of an n-sample block at which the nearest path point is searched (every
        NEAREST_EVERY-th and the last), and all n sample indices (cached per n)."""
        if self._pick_cache[0] != n:
            picks = np.unique(np.append(np.arange(0, n, NEAREST_EVERY), n - 1))
            self._pick_cache = (n, picks, np.arange(n))
        return self._pick_cache[1], self._pick_cache[2]

    def _require_reset(self) -> tuple[PathSampler, np.random.Generator]:
        if self._sampler is None or self._rng is None:
            raise HumanModelError(f"human {self.name!r}: call reset() before wrench()")
        return self._sampler, self._rng

    def _hysteresis(
        self,
        t: F64,
        s: F64,
        p: F64,
        q: F64,
        v: F64,
        w: F64,
        e_pos: F64,
        e_rot: F64,
        rng: np.random.Generator,
    ) -> tuple[NDArray[np.bool_], list[tuple[int, tuple[float, float, float]]]]:
        """Active mask (N,) and [(sample index, choice)] from the block start / each onset."""
        prm = self.params
        n = t.shape[0]
        act = np.zeros(n, dtype=bool)
        changes = [(0, self._choice)]
        i = 0
        while i < n:
            if self.active_:
                rel = prm.release_ratio * self._release_scale
                done = (
                    (e_pos[i:] < rel * prm.pos_threshold_m)
                    & (e_rot[i:] < rel * prm.rot_threshold_rad)
                ) | (t[i:] >= self.onset_t_ + prm.max_push_s)
                j = _first(done)
                if j < 0:
                    act[i:] = True
                    break
                act[i : i + j] = True
                i += j
                self.active_ = False
                self.refractory_until_ = float(t[i]) + prm.refractory_s
                self.last_events_.append(("correction_end", float(t[i])))
            else:
                sc = self.threshold_scale_
                start = (t[i:] >= self.refractory_until_) & (
                    (e_pos[i:] > prm.pos_threshold_m * sc)
                    | (e_rot[i:] > prm.rot_threshold_rad * sc)
                )
                j = _first(start)
                if j < 0:
                    break
                i += j
                self._onset(float(t[i]), float(s[i]), p[i], q[i], v[i], w[i], rng)
                changes.append((i, self._choice))
        return act, changes

    def _onset(
        self, t: float, s: float, p: F64, q: F64, v: F64, w: F64, rng: np.random.Generator
    ) -> None:
        """Start a correction at time t: choose the candidate, then apply fatigue."""
        prm = self.params
        scores = self._scores(s, p, q, v, w)
        z = prm.beta * (scores - scores.max())
        prob = np.exp(z)
        cdf = np.cumsum(prob)
        c = min(int(np.searchsorted(cdf, rng.random() * cdf[-1], side="right")), cdf.size - 1)
        mistake = bool(rng.random() < prm.mistake_prob)
        kg, kt = divmod(c, self._taus.size)
        tau, mult = float(self._taus[kt]), float(self._gains[kg])
        self._choice = (tau, mult * self.gain_scale_, -1.0 if mistake else 1.0)
        self._release_scale = self.threshold_scale_
        self.corrections_.append(
            {
                "index": self.n_corrections_,
                "t_s": t,
                "lookahead_s": tau,
                "gain": mult * self.gain_scale_,
                "fatigue_gain": self.gain_scale_,
                "mistake": int(mistake),
                "score": float(scores.flat[c]),
            }
        )
        self.last_events_.append(("correction_start", t))
        self.active_ = True
        self.onset_t_ = t
        self.n_corrections_ += 1
        self.gain_scale_ = max(prm.fatigue_floor, self.gain_scale_ * (1.0 - prm.fatigue_rate))
        self.threshold_scale_ *= 1.0 + prm.threshold_growth

    def _scores(self, s: float, p: F64, q: F64, v: F64, w: F64) -> F64:
        """Dimensionless candidate scores (n_gain_levels, n_lookahead); see the module doc."""
        prm, sampler = self.params, self._require_reset()[0]
        taus = self._taus
        r_p, r_q = sampler.pose(s + taus)  # (J, 3), (J, 4)
        to_target = r_p - p  # (J, 3)
        rot_target = rotation_error(r_q, np.broadcast_to(q, (taus.size, 4)))  # (J, 3)
        dev_p = to_target - v * taus[:, None]  # future deviation without a push (J, 3)
        dev_r = rot_target - w * taus[:, None]
        gk = (self._gains * self.gain_scale_)[:, None, None]  # (G, 1, 1)
        force = _clip_norm(gk * prm.stiffness_N_m * to_target[None], prm.max_force_N)
        torque = _clip_norm(gk * prm.rot_stiffness_Nm_rad * rot_target[None], prm.max_torque_Nm)

        def gain_of(dev: F64, shift: F64) -> F64:  # D(0) - D(δ) per candidate, (G, J)
            d0 = np.linalg.norm(dev, axis=1).mean()
            dc = np.linalg.norm(dev[None, None] - shift[:, :, None, :], axis=3).mean(axis=2)
            out: F64 = d0 - dc
            return out

        red_p = gain_of(dev_p, prm.assumed_compliance_m_N * force)
        red_r = gain_of(dev_r, prm.assumed_rot_compliance_rad_Nm * torque)
        effort = np.linalg.norm(force, axis=2) / prm.max_force_N + (
            np.linalg.norm(torque, axis=2) / prm.max_torque_Nm
        )
        out: F64 = (
            red_p / prm.pos_threshold_m + red_r / prm.rot_threshold_rad - prm.effort_weight * effort
        )
        return out

    def _integrate(
        self,
        err: F64,
        dt: F64,
        sel: slice | NDArray[np.intp],
        changes: list[tuple[int, tuple[float, float, float]]],
        n: int,
    ) -> F64:
        """∫ err dt (n_c, 6) over the contact samples, restarted at every onset of the block
        (changes[1:]) and carried across blocks; see the module docstring, step 4."""
        idx = np.arange(n)[sel]
        onsets = np.array([i0 for i0, _ in changes[1:]], dtype=np.intp)
        segment = np.searchsorted(onsets, idx, side="right")
        raw = np.cumsum(err * dt[:, None], axis=0)
        out = raw + self._integral
        for s in range(1, int(segment.max(initial=0)) + 1):
            rows = np.flatnonzero(segment == s)
            if rows.size:  # restart at the onset: subtract what came before in this block
                out[rows] = raw[rows] - (raw[rows[0] - 1] if rows[0] > 0 else 0.0)
        if out.shape[0]:
            self._integral = out[-1].copy()
        return out

    def _envelope(self, act: NDArray[np.bool_], dt: F64) -> F64:
        """Contact envelope (N,) in [0, 1]: linear ramps of ramp_s toward the active state."""
        ramp = self.params.ramp_s
        if ramp == 0.0:
            env = act.astype(np.float64)
        elif self.envelope_ >= 1.0 and act.all():  # steady push
            env = np.ones(act.shape[0])
        else:
            env = np.empty(act.shape[0])
            bounds = [0, *(np.flatnonzero(np.diff(act)) + 1).tolist(), act.shape[0]]
            a = self.envelope_
            for i0, i1 in itertools.pairwise(bounds):
                sgn = 1.0 if act[i0] else -1.0
                seg = np.clip(a + sgn * np.cumsum(dt[i0:i1]) / ramp, 0.0, 1.0)
                env[i0:i1] = seg
                a = float(seg[-1])
        self.envelope_ = float(env[-1])
        return env

    def _noise(self, n: int, dt: float, rng: np.random.Generator) -> F64:
        """(n, 6) low-pass Gaussian noise [N, N·m] for the n contact samples of a block.

        Unit AR(1) y_i = a y_(i-1) + sqrt(1 - a²) x_i, a = exp(-dt / noise_corr_s), scaled per
        axis. Drawn only while in contact; the state carries over gaps (it stays a stationary
        sample), so the process is statistically the same whatever the contact pattern.
        """
        white = rng.standard_normal((n, 6))
        tc = self.params.noise_corr_s
        if tc == 0.0:
            y: Any = white
        elif n * dt / tc < 30.0:  # closed form: y_i = a^(i+1) [y_prev + c Σ_j≤i a^-(j+1) x_j]
            a = math.exp(-dt / tc)
            key = (n, a)
            if self._apow[0] != key:
                self._apow = (key, (a ** np.arange(1.0, n + 1.0))[:, None])
            apow = self._apow[1]
            y = apow * (self._noise_y + math.sqrt(1.0 - a * a) * np.cumsum(white / apow, axis=0))
        else:
            a = math.exp(-dt / tc)
            y, _ = lfilter(
                [math.sqrt(1.0 - a * a)], [1.0, -a], white, axis=0, zi=a * self._noise_y[None]
            )
        self._noise_y = np.array(y[-1], dtype=np.float64)
        out: F64 = y * self._noise_scale
        return out
