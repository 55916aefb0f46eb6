"""Sparse online Gaussian-process regression with a fixed budget (Csató & Opper 2002).

Csató, L. & Opper, M. (2002), "Sparse on-line Gaussian processes", Neural Computation 14(3),
641–668 — the budgeted GP used for GP-Q by Chowdhary, Liu, Grande, Walsh, How & Carin (2014),
"Off-policy reinforcement learning with Gaussian processes", IEEE/CAA J. Autom. Sinica 1(3);
the novelty test is the approximate-linear-dependence (ALD) test of Engel, Mannor & Meir's GPTD
(ICML 2003; "Reinforcement learning with Gaussian processes", ICML 2005).

Representation. A dictionary D of m ≤ ``budget`` basis inputs, and

    mean(x) = k_D(x)ᵀ α,     var(x) = k(x, x) + k_D(x)ᵀ C k_D(x),     Q = K_DD⁻¹,

with α (m,), C (m, m) and Q (m, m) kept by rank-one updates. One observation (x, y) with
Gaussian noise σ_n²: q = (y − mean)/(var + σ_n²), r = −1/(var + σ_n²), ê = Q k_D(x) and the
novelty γ = k(x, x) − k_D(x)ᵀ ê (the squared distance of φ(x) from the span of the dictionary).
* γ > ``novelty_tol`` · σ_f²: x joins D: s = [C k; 1], α ← [α; 0] + q s, C ← [C 0; 0 0] + r s sᵀ,
  Q ← [Q 0; 0 0] + γ⁻¹ [ê; −1][ê; −1]ᵀ. If D now exceeds the budget, the element with the least
  score ε_i = α_i² / (Q_ii + C_ii) (Csató & Opper's KL-based score of a basis vector) is removed
  by their rank-one deletion equations.
* otherwise the update is projected onto D: s = C k + ê, α ← α + q s, C ← C + r s sᵀ.
Every update costs O(m²) ≤ O(budget²) whatever the number of observations; arrays are allocated
once at budget + 1. ``refresh_every`` updates Q is recomputed from K_DD (O(m³), amortised O(m²))
so that rank-one round-off cannot accumulate.

Kernel: squared exponential with one length scale per input dimension (ARD),
k(x, x') = σ_f² exp(−½ Σ_d ((x_d − x'_d)/ℓ_d)²). Defaults: σ_f = ``signal_std`` = 5.0, σ_n =
``noise_std`` = 1.0 (both in the units of y), budget = 100, novelty_tol = 0.05, refresh_every
= 1000 updates; ``length_scales`` (d,) have no default (the caller's input units).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError

Array = NDArray[np.float64]


class SparseOnlineGP:
    """Budgeted sparse online GP regression (see the module docstring for every default)."""

    def __init__(
        self,
        length_scales: Array,
        *,
        signal_std: float = 5.0,
        noise_std: float = 1.0,
        budget: int = 100,
        novelty_tol: float = 0.05,
        refresh_every: int = 1000,
    ) -> None:
        ell = np.asarray(length_scales, dtype=np.float64).reshape(-1)
        if ell.size == 0 or not np.all(np.isfinite(ell)) or np.any(ell <= 0):
            raise LearnerError(f"sparse GP length_scales must be finite and > 0, got {ell!r}")
        for name, value in (("signal_std", signal_std), ("noise_std", noise_std)):
            if not (math.isfinite(value) and value > 0):
                raise LearnerError(f"sparse GP {name} must be > 0, got {value!r}")
        if isinstance(budget, bool) or not isinstance(budget, int) or not 2 <= budget <= 5000:
            raise LearnerError(f"sparse GP budget must be an integer in [2, 5000], got {budget!r}")
        if not (math.isfinite(novelty_tol) and 0.0 < novelty_tol < 1.0):
            raise LearnerError(f"sparse GP novelty_tol must be in (0, 1), got {novelty_tol!r}")
        if (
            isinstance(refresh_every, bool)
            or not isinstance(refresh_every, int)
            or refresh_every < 1
        ):
            raise LearnerError(f"sparse GP refresh_every must be >= 1, got {refresh_every!r}")
        self.length_scales = ell
        self.signal_var = float(signal_std) ** 2
        self.noise_var = float(noise_std) ** 2
        self.budget = budget
        self.novelty_tol = float(novelty_tol)
        self.refresh_every = refresh_every
        self.dim = int(ell.size)
        cap = budget + 1
        self._x = np.zeros((cap, self.dim))  # dictionary inputs, already divided by ℓ
        self._sq = np.zeros(cap)  # their squared norms
        self._alpha = np.zeros(cap)
        self._c = np.zeros((cap, cap))
        self._q = np.zeros((cap, cap))
        self.size_ = 0
        self.n_updates_ = 0
        self.n_deleted_ = 0
        self.version_ = 0

    # ---- prediction -----------------------------------------------------------------------

    def _kernel(self, xs: Array) -> Array:
        """k_D(x) for scaled inputs xs (N, d): (N, m)."""
        m = self.size_
        d2 = (xs * xs).sum(axis=1)[:, None] + self._sq[None, :m] - 2.0 * (xs @ self._x[:m].T)
        out: Array = self.signal_var * np.exp(-0.5 * np.maximum(d2, 0.0))
        return out

    def kernel_vectors(self, x: Array) -> Array:
        """k_D(x) (N, m) at inputs x (N, d); valid until the dictionary changes (`version_`)."""
        return self._kernel(self._scaled(x)) if self.size_ else np.zeros((len(np.atleast_2d(x)), 0))

    def mean_from_kernel(self, k: Array) -> Array:
        """Posterior mean (N,) from kernel vectors k (N, m) of `kernel_vectors`."""
        if k.shape[1] != self.size_:
            raise LearnerError(f"kernel vectors have {k.shape[1]} columns, dictionary {self.size_}")
        out: Array = k @ self._alpha[: self.size_]
        return out

    def _scaled(self, x: Array) -> Array:
        xs = np.asarray(x, dtype=np.float64)
        if xs.ndim == 1:
            xs = xs[None]
        if xs.ndim != 2 or xs.shape[1] != self.dim:
            raise LearnerError(f"sparse GP inputs must have shape (N, {self.dim}), got {xs.shape}")
        if not np.all(np.isfinite(xs)):
            raise LearnerError("sparse GP inputs contain NaN or inf")
        out: Array = xs / self.length_scales
        return out

    def predict_mean(self, x: Array) -> Array:
        """Posterior mean (N,) at inputs x (N, d) (or (d,))."""
        xs = self._scaled(x)
        if self.size_ == 0:
            return np.zeros(len(xs))
        out: Array = self._kernel(xs) @ self._alpha[: self.size_]
        return out

    def predict(self, x: Array) -> tuple[Array, Array]:
        """Posterior mean (N,) and variance (N,) (≥ 0, without the noise) at inputs x (N, d)."""
        xs = self._scaled(x)
        m = self.size_
        if m == 0:
            return np.zeros(len(xs)), np.full(len(xs), self.signal_var)
        k = self._kernel(xs)
        mean = k @ self._alpha[:m]
        var = self.signal_var + np.einsum("nm,nm->n", k @ self._c[:m, :m], k)
        return mean, np.maximum(var, 0.0)

    # ---- update ---------------------------------------------------------------------------

    def update(self, x: Array, y: float) -> None:
        """Condition on one observation y (scalar) at input x (d,); O(budget²)."""
        xs = self._scaled(x)
        if xs.shape[0] != 1:
            raise LearnerError(f"sparse GP update takes one input (d,), got {xs.shape}")
        if not math.isfinite(y):
            raise LearnerError(f"sparse GP target must be finite, got {y!r}")
        m = self.size_
        k = self._kernel(xs)[0] if m else np.zeros(0)
        alpha, c, qm = self._alpha[:m], self._c[:m, :m], self._q[:m, :m]
        ck = c @ k
        mean = float(k @ alpha)
        var = max(self.signal_var + float(k @ ck), 0.0)
        denom = var + self.noise_var
        q_coef, r_coef = (y - mean) / denom, -1.0 / denom
        e_hat = qm @ k
        gamma = self.signal_var - float(k @ e_hat)
        if gamma > self.novelty_tol * self.signal_var:
            s = np.append(ck, 1.0)
            self._x[m] = xs[0]
            self._sq[m] = float(xs[0] @ xs[0])
            self.version_ += 1
            self._alpha[m] = 0.0
            self._c[m, : m + 1] = 0.0
            self._c[: m + 1, m] = 0.0
            self._q[m, : m + 1] = 0.0
            self._q[: m + 1, m] = 0.0
            n1 = m + 1
            self._alpha[:n1] += q_coef * s
            self._c[:n1, :n1] += r_coef * np.outer(s, s)
            e_ext = np.append(e_hat, -1.0)
            self._q[:n1, :n1] += np.outer(e_ext, e_ext) / gamma
            self.size_ = n1
            if n1 > self.budget:
                self._delete(self._least_informative())
        else:
            s = ck + e_hat
            self._alpha[:m] += q_coef * s
            self._c[:m, :m] += r_coef * np.outer(s, s)
        self.n_updates_ += 1
        if self.n_updates_ % self.refresh_every == 0:
            self._refresh()

    def _least_informative(self) -> int:
        m = self.size_
        diag_q = np.diag(self._q[:m, :m])
        diag_c = np.diag(self._c[:m, :m])
        score = self._alpha[:m] ** 2 / np.maximum(diag_q + diag_c, 1e-12)
        return int(np.argmin(score))

    def _delete(self, i: int) -> None:
        """Remove dictionary element i (Csató & Opper 2002, deleting a basis vector), O(m²)."""
        m = self.size_
        last = m - 1
        if i != last:  # move element i to the end
            for arr in (self._x, self._sq, self._alpha):
                arr[[i, last]] = arr[[last, i]]
            for mat in (self._c, self._q):
                mat[[i, last], :m] = mat[[last, i], :m]
                mat[:m, [i, last]] = mat[:m, [last, i]]
        a_star = self._alpha[last]
        c_star, q_star = self._c[last, last], self._q[last, last]
        cs, qs = self._c[:last, last].copy(), self._q[:last, last].copy()
        self._alpha[:last] -= a_star * qs / q_star
        self._c[:last, :last] += c_star * np.outer(qs, qs) / q_star**2
        self._c[:last, :last] -= (np.outer(qs, cs) + np.outer(cs, qs)) / q_star
        self._q[:last, :last] -= np.outer(qs, qs) / q_star
        self.size_ = last
        self.n_deleted_ += 1

    def _refresh(self) -> None:
        """Q ← K_DD⁻¹ recomputed (a small jitter keeps it finite)."""
        m = self.size_
        if m == 0:
            return
        x = self._x[:m]
        diff = x[:, None, :] - x[None, :, :]
        kdd = self.signal_var * np.exp(-0.5 * np.einsum("ijd,ijd->ij", diff, diff))
        kdd[np.diag_indices(m)] += 1e-9 * self.signal_var
        self._q[:m, :m] = np.linalg.inv(kdd)

    def state_dict(self) -> dict[str, Any]:
        """Settings and the dictionary size (JSON-able)."""
        return {
            "length_scales": [float(v) for v in self.length_scales],
            "signal_std": math.sqrt(self.signal_var),
            "noise_std": math.sqrt(self.noise_var),
            "budget": self.budget,
            "novelty_tol": self.novelty_tol,
            "size": self.size_,
            "n_updates": self.n_updates_,
            "n_deleted": self.n_deleted_,
        }
