"""`tabletop`: clear a table of two objects, as a sequence of options (``kind = "sequential"``).

Scene (world frame = robot base, z up, m; the table top is z = 0, `TABLE_HEIGHT_WORLD_M`): the
``mug`` stands on the table with its grasp point (the EE's link-7 origin when grasping) at
(−0.30, −0.50, 0.10), the ``box`` at (0.05, −0.45, 0.10); their places, on trays 5 cm high,
are (−0.40, −0.40, 0.15) and (0.20, −0.35, 0.15); the wipe point of the table is (0.30, −0.50,
0.08). Home is the study's ``pick_basic`` configuration (EE at (−0.114, −0.578, 0.565)), the
start and the goal of every episode. Every position is reached by IK at home's EE orientation
(`phri_data.planning.options`). The layout is this toolkit's choice: inside the JACO2's reach
in front of home (peak EE speed 0.57–0.73 m/s on the planned sequences), the wipe point 0.25 m
from the nearest grasp point, and one order clearly shorter: the mug first plans 3.46 m of EE
path (on the grid), the box first 0.68 m more (`phri_data.planning.options`).

Options (`available` gives the robot's preconditions, `apply` their planned effect):
* ``pick:<object>``: move above the object, descend to its grasp point, hold, rise — the grasp;
  needs an empty hand and the object on the table;
* ``place:<object>``: the same at the object's place — the release; needs the object in hand;
* ``clear``: the same at the wipe point — the wipe; needs an empty hand and a table not wiped
  yet; it sweeps any object still on the table off it (lost: it can no longer be placed);
* ``home``: move home and stay — the episode's last option; always available, and the only one
  once ``max_options − 1`` = 5 options are done.
Timing (`option_s` = 4 s per option, the episode's first at t = 0): a pause of ``pause_s`` =
0.5 s where the option is decided (the robot waits for advice), a transit of 2 s at
``approach_m`` = 0.15 m above the target (minimum jerk in joint space), descend 0.5 s, hold
0.5 s, rise 0.5 s; ``home``: the pause, a 2 s transit, 1.5 s at home. Six options take the
whole ``duration_s`` = 24 s; a sequence ending earlier stays home. These durations are this
toolkit's choice.

What happened is read off the EE positions x_i at the waypoint grid (0.5 s, so that two samples
fall in each hold; `replay`): with an empty hand, x_i within ``tolerance_m`` = 0.03 m of an
object's grasp point on the table grasps it; holding it, within tolerance of its place releases
it there; within tolerance of the wipe point, the first time, wipes the table.

Features Φ(ξ) of joint waypoints ξ (W, 7) on the grid (cost form, i ≥ 1):
* ``path``     Σ ‖x_i − x_{i−1}‖, the EE path length (m);
* ``unplaced`` objects not at their place at the end (count);
* ``untidy``   0 when the table was wiped while no object stood on it, else 1;
* ``away``     ‖x_{W−1} − x_home‖, the EE's distance from home at the end (m).
θ* = [1, 5, 3, 5] (the person's: a metre of path against 5 per object left, 3 for an unwiped
table, 5 per metre from home; this toolkit's choice, such that either successful sequence, 3.5
or 4.1 m of path, earns more than any failing one, the best of which, no wipe, loses 5.9);
θ0 = [1, 0, 0, 0] (the robot knows only that motion costs, so the θ0-optimal plan stays home).
``update_gain`` is 0: no learner here updates weights. The gradients of ``path`` and ``away``
are analytic; ``unplaced`` and ``untidy`` are piecewise constant (gradient 0). An episode
succeeds (`succeeded`) when every object is placed, the table wiped empty and the EE within
tolerance of home: then ``unplaced + untidy + away`` ≤ tolerance_m, the sessions table's
``task_cost`` (the sum of every feature but the first).

The person advises (`phri_data.humans.adviser`) and keeps their hands off the arm on this
task: the session's human is wrapped in `HandsOff` (zero wrench).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Final, Literal

import numpy as np

from phri_data.errors import TaskError
from phri_data.robot.description import N_JOINTS
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks.base import (
    Array,
    Scene,
    check_task_fields,
    n_waypoints_of,
    table_scene,
    theta_array,
)
from phri_data.tasks.features import HUMAN_CENTER_WORLD_M, check_waypoints
from phri_data.tasks.study import study_config_rad

HOME: Final = "home"
CLEAR: Final = "clear"
FEATURE_NAMES: Final = ("path", "unplaced", "untidy", "away")
Point = tuple[float, float, float]


def pick(name: str) -> str:
    """The option that grasps object `name`."""
    return f"pick:{name}"


def place(name: str) -> str:
    """The option that puts object `name` at its place."""
    return f"place:{name}"


@dataclass(frozen=True)
class TableObject:
    """An object: its grasp point on the table and its place (world m, EE link-7 origin)."""

    name: str
    grasp_world_m: Point
    place_world_m: Point


@dataclass(frozen=True)
class TableState:
    """Where an episode stands: objects on the table / placed / lost (task order), the object in
    hand, whether the table was wiped (and wiped while empty), the options done, the keypose
    the arm rests at (``home`` or the last option's name) and whether ``home`` ended it."""

    on_table: tuple[str, ...]
    placed: tuple[str, ...] = ()
    lost: tuple[str, ...] = ()
    held: str | None = None
    wiped: bool = False
    wiped_empty: bool = False
    n_options: int = 0
    location: str = HOME
    done: bool = False


@dataclass(frozen=True)
class TabletopTask:
    """A sequential table-clearing task (data + pure functions); see the module docstring."""

    name: str
    objects: tuple[TableObject, ...]
    wipe_world_m: Point
    start_q_rad: tuple[float, ...]
    goal_q_rad: tuple[float, ...]
    duration_s: float = 24.0
    waypoint_dt_s: float = 0.5
    option_s: float = 4.0
    pause_s: float = 0.5
    transit_s: float = 2.0
    vertical_s: float = 0.5
    approach_m: float = 0.15
    tolerance_m: float = 0.03
    feature_names: tuple[str, ...] = FEATURE_NAMES
    theta_star: tuple[float, ...] = (1.0, 5.0, 3.0, 5.0)
    theta0: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    update_gain: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    theta_min: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    theta_max: tuple[float, ...] = (1.0, 5.0, 3.0, 5.0)
    kind: Literal["sequential"] = field(default="sequential", init=False)
    study_task_id: None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if self.feature_names != FEATURE_NAMES:
            raise TaskError(f"task {self.name!r}: feature_names must be {FEATURE_NAMES}")
        check_task_fields(self)
        names = [o.name for o in self.objects]
        if not names or len(set(names)) != len(names) or any(":" in n for n in names):
            raise TaskError(f"task {self.name!r}: objects need distinct names without ':'")
        points = [self.wipe_world_m, *(p for o in self.objects for p in (o.grasp_world_m,))]
        for p in (*points, *(o.place_world_m for o in self.objects)):
            if len(p) != 3 or not all(np.isfinite(v) for v in p) or p[2] <= 0.0:
                raise TaskError(f"task {self.name!r}: {p} is not a point above the table (m)")
        for name in ("option_s", "pause_s", "transit_s", "vertical_s", "approach_m"):
            if not getattr(self, name) > 0:
                raise TaskError(f"task {self.name!r}: {name} must be > 0")
        if abs(self.pause_s + self.transit_s + 3 * self.vertical_s - self.option_s) > 1e-9:
            raise TaskError(f"task {self.name!r}: pause + transit + 3 vertical must be option_s")
        if self.max_options * self.option_s > self.duration_s + 1e-9:
            raise TaskError(f"task {self.name!r}: {self.max_options} options exceed duration_s")
        if not 0 < self.tolerance_m < 0.5 * self.approach_m:
            raise TaskError(f"task {self.name!r}: tolerance_m must be in (0, approach_m / 2)")

    # ---- options ---------------------------------------------------------------------------

    @property
    def max_options(self) -> int:
        """Options of a full episode: pick and place per object, clear, home (2n + 2)."""
        return 2 * len(self.objects) + 2

    @property
    def options(self) -> tuple[str, ...]:
        """Every option, in a fixed order: picks, places, clear, home."""
        names = [o.name for o in self.objects]
        return (*map(pick, names), *map(place, names), CLEAR, HOME)

    def target_world_m(self, option: str) -> Point:
        """The EE position (3,) world m where an option (not ``home``) does its work."""
        kind, _, name = option.partition(":")
        if option == CLEAR:
            return self.wipe_world_m
        for obj in self.objects:
            if name == obj.name and kind in ("pick", "place"):
                return obj.grasp_world_m if kind == "pick" else obj.place_world_m
        raise TaskError(f"task {self.name!r}: no option {option!r}; options: {self.options}")

    def initial_state(self) -> TableState:
        """Every object on the table, the hand empty, at home."""
        return TableState(on_table=tuple(o.name for o in self.objects))

    def available(self, state: TableState) -> tuple[str, ...]:
        """The options the robot can start in `state`, in `options` order (empty once done)."""
        if state.done:
            return ()
        if state.n_options >= self.max_options - 1:
            return (HOME,)
        out: list[str] = []
        if state.held is None:
            out += [pick(n) for n in state.on_table]
        else:
            out.append(place(state.held))
        if state.held is None and not state.wiped:
            out.append(CLEAR)
        return (*out, HOME)

    def apply(self, state: TableState, option: str) -> TableState:
        """The state after executing an available `option` as planned."""
        if option not in self.available(state):
            raise TaskError(
                f"task {self.name!r}: option {option!r} is not available; available: "
                f"{', '.join(self.available(state)) or '(none)'}"
            )
        after = replace(state, n_options=state.n_options + 1, location=option)
        if option == HOME:
            return replace(after, done=True)
        kind, _, name = option.partition(":")
        event = "wipe" if option == CLEAR else ("grasp" if kind == "pick" else "release")
        return _event(after, event, name)

    def outcome_features(self, state: TableState) -> tuple[float, float]:
        """(unplaced, untidy) of a state (count, 0/1)."""
        return float(len(self.objects) - len(state.placed)), 0.0 if state.wiped_empty else 1.0

    # ---- what happened ----------------------------------------------------------------------

    def replay(self, ee_world_m: Array) -> TableState:
        """The state reached by an EE path (W, 3) world m sampled on the waypoint grid (module
        docstring; ``done`` and ``location`` are not read off a path)."""
        pos = np.asarray(ee_world_m, dtype=np.float64).reshape(-1, 3)
        state = self.initial_state()
        grasp = {o.name: np.asarray(o.grasp_world_m) for o in self.objects}
        places = {o.name: np.asarray(o.place_world_m) for o in self.objects}
        wipe, tol = np.asarray(self.wipe_world_m), self.tolerance_m
        for x in pos:
            if not state.wiped and np.linalg.norm(x - wipe) <= tol:
                state = _event(state, "wipe", "")
            if state.held is None:
                near = [n for n in state.on_table if np.linalg.norm(x - grasp[n]) <= tol]
                if near:
                    state = _event(state, "grasp", near[0])
            elif np.linalg.norm(x - places[state.held]) <= tol:
                state = _event(state, "release", state.held)
        return state

    def succeeded(self, xi: Array, kinematics: ArmKinematics) -> bool:
        """Whether joint waypoints xi (W, 7) on the grid placed every object, wiped the table
        empty and ended within tolerance_m of home."""
        phi = self.features(xi, kinematics)
        return bool(phi[1] == 0.0 and phi[2] == 0.0 and phi[3] <= self.tolerance_m)

    # ---- Task protocol ----------------------------------------------------------------------

    @property
    def n_waypoints(self) -> int:
        """T / waypoint_dt_s + 1."""
        return n_waypoints_of(self.duration_s, self.waypoint_dt_s)

    def waypoint_times_s(self) -> Array:
        """(W,) seconds from the episode start."""
        return np.arange(self.n_waypoints, dtype=np.float64) * self.waypoint_dt_s

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ = [path (m), unplaced, untidy, away (m)] of joint waypoints xi (W, 7)."""
        xi = check_waypoints(xi)
        pos = kinematics.ee_positions(xi)
        return self._phi(pos, kinematics)

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ (4,) and ∂Φ/∂ξ (4, W, 7); smoothing is ignored (the discrete terms are flat)."""
        xi = check_waypoints(xi)
        pos, _, jac = kinematics.ee_poses_and_jacobians(xi)
        jv = jac[:, :3, :]
        step = np.diff(pos, axis=0)
        length = np.linalg.norm(step, axis=1)
        unit = step / np.where(length > 0.0, length, np.inf)[:, None]
        grads = np.zeros((4, len(xi), N_JOINTS))
        grads[0, 1:] += np.einsum("nk,nkj->nj", unit, jv[1:])
        grads[0, :-1] -= np.einsum("nk,nkj->nj", unit, jv[:-1])
        to_home = pos[-1] - kinematics.ee_position(np.asarray(self.start_q_rad))
        dist = float(np.linalg.norm(to_home))
        if dist > 0.0:
            grads[3, -1] = (to_home / dist) @ jv[-1]
        return self._phi(pos, kinematics), grads

    def _phi(self, pos: Array, kinematics: ArmKinematics) -> Array:
        home = kinematics.ee_position(np.asarray(self.start_q_rad, dtype=np.float64))
        unplaced, untidy = self.outcome_features(self.replay(pos))
        path = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum())
        return np.array([path, unplaced, untidy, float(np.linalg.norm(pos[-1] - home))])

    def cost(self, theta: Sequence[float] | Array, xi: Array, kinematics: ArmKinematics) -> float:
        """θᵀΦ(ξ)."""
        th = theta_array(theta, len(self.feature_names))
        return float(th @ self.features(xi, kinematics))

    def clip_theta(self, theta: Sequence[float] | Array) -> Array:
        """θ clipped to [theta_min, theta_max]."""
        th = theta_array(theta, len(self.feature_names))
        return np.clip(th, self.theta_min, self.theta_max).astype(np.float64)

    def scene(self, kinematics: ArmKinematics) -> Scene:
        """Table plane, the human, and home as start and goal EE pose."""
        return table_scene(kinematics, self.start_q_rad, self.goal_q_rad, HUMAN_CENTER_WORLD_M)


def _event(state: TableState, event: str, name: str) -> TableState:
    """A grasp of / release of object `name`, or a wipe ("wipe"; it loses what is on the
    table), applied to `state`."""
    if event == "grasp":
        return replace(state, on_table=_without(state.on_table, name), held=name)
    if event == "release":
        return replace(state, placed=(*state.placed, name), held=None)
    return replace(
        state,
        wiped=True,
        wiped_empty=not state.on_table,
        lost=(*state.lost, *state.on_table),
        on_table=(),
    )


def _without(names: tuple[str, ...], name: str) -> tuple[str, ...]:
    return tuple(n for n in names if n != name)


HOME_Q: Final = study_config_rad("pick_basic")

TABLETOP: Final = TabletopTask(
    name="tabletop",
    objects=(
        TableObject("mug", (-0.30, -0.50, 0.10), (-0.40, -0.40, 0.15)),
        TableObject("box", (0.05, -0.45, 0.10), (0.20, -0.35, 0.15)),
    ),
    wipe_world_m=(0.30, -0.50, 0.08),
    start_q_rad=HOME_Q,
    goal_q_rad=HOME_Q,
)
"""Two objects to the shelf, wipe the table, go home (module docstring)."""

SEQUENTIAL_TASKS: Final = (TABLETOP,)
