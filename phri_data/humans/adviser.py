"""A simulated adviser: the person says which option the robot should do next (and, on a
sequential task, keeps their hands off the arm: `HandsOff`).

At a decision of a sequential task the robot asks (`SimulatedAdviser.advise`); the person
answers ``latency_s`` later with an option among those available: with probability
``accuracy`` the first option of the best continuation under the person's own weights θ*
(``best``, e.g. `phri_data.planning.options.best_option` on the task's model), otherwise one
of the other available options, uniformly (when there is no other, the advice is right). Every
answer draws exactly two uniform numbers from the adviser's generator, so a run is reproducible
whatever the answers. The advice is a spoken hint: it moves nothing (the physical human is the
session's `HumanModel`).

Defaults (this toolkit's choice): accuracy 0.9, latency 0.3 s — a spoken reply to a yes/no
question comes after a gap of about 0.2–0.3 s in conversation (Stivers et al. 2009, "Universals
and cultural variation in turn-taking in conversation", PNAS 106: modal gap ≈ 0–200 ms, mean
offsets up to ≈ 470 ms across ten languages).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError
from phri_data.humans.base import HumanModel, ParamValue
from phri_data.humans.path import PreferredPath

State = TypeVar("State")
F64 = NDArray[np.float64]
MAX_LATENCY_S = 60.0
"""Longest latency accepted (s)."""


@dataclass(frozen=True)
class Advice:
    """One answer: asked at ``requested_s``, heard at ``arrives_s`` (session s); the advised
    ``option`` and whether it is the person's best (``correct``)."""

    requested_s: float
    arrives_s: float
    option: str
    correct: bool


class SimulatedAdviser(Generic[State]):
    """Advice right with probability ``accuracy``, ``latency_s`` after the question."""

    def __init__(self, accuracy: float = 0.9, latency_s: float = 0.3) -> None:
        if not (math.isfinite(accuracy) and 0.0 <= accuracy <= 1.0):
            raise HumanModelError(f"adviser: accuracy must be in [0, 1], got {accuracy!r}")
        if not (math.isfinite(latency_s) and 0.0 <= latency_s <= MAX_LATENCY_S):
            raise HumanModelError(
                f"adviser: latency_s must be in [0, {MAX_LATENCY_S:g}] s, got {latency_s!r}"
            )
        self.accuracy = float(accuracy)
        self.latency_s = float(latency_s)
        self._best: Callable[[State], str] | None = None
        self._rng: np.random.Generator | None = None

    def reset(self, best: Callable[[State], str], rng: np.random.Generator) -> None:
        """Advise by `best` (state -> the person's best option) with draws from rng."""
        self._best, self._rng = best, rng

    def advise(self, t_s: float, state: State, available: Sequence[str]) -> Advice:
        """The answer to a question asked at t_s (s) in `state` with `available` options."""
        if self._best is None or self._rng is None:
            raise HumanModelError("adviser used before reset()")
        if not available:
            raise HumanModelError("adviser: no option is available to advise")
        u_right, u_pick = self._rng.random(2)
        best = self._best(state)
        others = [o for o in available if o != best]
        if best not in available:
            raise HumanModelError(f"adviser: the best option {best!r} is not in {available}")
        if u_right < self.accuracy or not others:
            option, correct = best, True
        else:
            option, correct = others[min(int(u_pick * len(others)), len(others) - 1)], False
        return Advice(float(t_s), float(t_s) + self.latency_s, option, correct)


class HandsOff:
    """The session's person when they keep their hands off the arm, so the wrench is exactly 0:
    on a sequential task (they advise instead, `SimulatedAdviser`, owned by the option
    learner), under a protocol without ``corrections`` (they answer comparisons, guide or stop
    instead, `phri_data.recorders.protocol`). Name, parameters and
    ``reset`` are those of the wrapped model (its participant is logged)."""

    def __init__(self, human: HumanModel) -> None:
        self.human = human
        self.name = human.name
        self.params = human.params

    def reset(self, preferred: PreferredPath, rng: np.random.Generator) -> None:
        self.human.reset(preferred, rng)

    def wrench(
        self,
        t_s: ArrayLike,
        ee_pos_world_m: ArrayLike,
        ee_quat_world_xyzw: ArrayLike,
        ee_vel_world_m_s: ArrayLike,
        ee_angvel_world_rad_s: ArrayLike,
    ) -> F64:
        """Zeros (N, 6) for the N sample times."""
        return np.zeros((np.atleast_1d(np.asarray(t_s)).shape[0], 6))

    def params_dict(self) -> dict[str, ParamValue]:
        return self.human.params_dict()
