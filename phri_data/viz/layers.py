"""The layers `phri view` adds on top of Rerun's own MCAP import, sent as columns.

Every layer is one `rerun.RecordingStream.send_columns` call per entity (never a per-row
``log`` at 1 kHz), on the session-time duration timeline (`phri_data.viz.timeline`, s since
the session start) that the imported arm also uses, so scrubbing moves the arm and these
layers together. 3D layers live under `WORLD_ROOT` in the ``world`` transform frame (the frame
of ``/ee_pose`` and the root of ``/tf_static``); plots live under `PLOTS_ROOT`.

| entity | archetype | what |
|---|---|---|
| ``/world/human/force`` | Arrows3D | F_H at the EE, `FORCE_ARROW_M_PER_N` m per N, 1 kHz (1) |
| ``/plots/force/magnitude`` | Scalars | ‖F_H‖ (N) (1) |
| ``/plots/force/tau_human/total`` | Scalars | ‖τ_H‖ over the 7 joints (N·m) (2) |
| ``/plots/force/tau_human/joint_<j>`` | Scalars | abs(τ_H,j), j = 1..7 (N·m) (2) |
| ``/world/human/hand_measured`` | Points3D | measured hand (mocap rate) |
| ``/world/human/hand_predicted`` | Ellipsoids3D | Kalman prediction, 2σ covariance ellipsoid |
| ``/world/human/hand_horizon`` | LineStrips3D | the predicted horizon |
| ``/world/paths/{planned,deformed,executed}`` | LineStrips3D | EE paths, one row per replan |
| ``/world/scene/*`` | Boxes3D, Cylinders3D, Ellipsoids3D, Arrows3D | table, keep-out, start/goal |
| ``/plots/theta/<feature>/<learner>`` | Scalars | θ̂(t) per learner; ``.../true`` is θ* |
| ``/events/log`` | TextLog | corrections (start/end), replans, goal reached, advice |
| ``/world/feedback/comparison`` | LineStrips3D | compared EE paths, chosen one highlighted (3) |
| ``/world/feedback/demonstration`` | LineStrips3D | each demonstrated EE path (3) |
| ``/world/feedback/estop`` | Points3D | each e-stop at the EE position of the stop (3) |
| ``/events/feedback`` | TextLog | comparisons, demonstrations, e-stops on the timeline (3) |
| ``/session/info`` | TextDocument | task, learner, human model and parameters, feedback counts |

(1) a simulated session, or any with a nonzero wrench; (2) instead, another session whose
wrench is absent or all zero but whose human joint torques are not (`force_source`: the
imported study sessions); (3) a session with feedback records (`phri_data.viz.feedback_layers`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np
import rerun as rr

from phri_data.viz.streams import F64, I64, SessionStreams, TimedPaths
from phri_data.viz.timeline import time_column

if TYPE_CHECKING:
    from phri_data.tasks.base import Scene

WORLD_FRAME: Final = "world"
WORLD_ROOT: Final = "/world"
PLOTS_ROOT: Final = "/plots"
FORCE_ARROW_M_PER_N: Final = 0.01
"""Arrow length per newton of human force (20 N draws 0.2 m)."""
EXECUTED_PATH_PERIOD_NS: Final = 100_000_000
"""The executed path grows in steps of 0.1 s (at most 100 points per simulated second)."""

COLORS: Final[Mapping[str, tuple[int, int, int, int]]] = {
    "force": (230, 60, 50, 255),
    "hand_measured": (250, 190, 40, 255),
    "hand_predicted": (160, 90, 230, 110),
    "horizon": (160, 90, 230, 255),
    "planned": (60, 120, 230, 255),
    "deformed": (240, 140, 30, 255),
    "executed": (40, 170, 80, 255),
    "table": (150, 120, 90, 90),
    "keepout": (220, 50, 50, 70),
    "human": (240, 200, 170, 120),
    "start": (40, 170, 80, 255),
    "goal": (200, 40, 160, 255),
    "true": (120, 120, 120, 255),
}
LEARNER_PALETTE: Final = (
    (31, 119, 180, 255),
    (255, 127, 14, 255),
    (44, 160, 44, 255),
    (214, 39, 40, 255),
    (148, 103, 189, 255),
    (140, 86, 75, 255),
    (227, 119, 194, 255),
)


def in_world(rec: rr.RecordingStream, entity: str) -> None:
    rec.log(entity, rr.CoordinateFrame(WORLD_FRAME), static=True)


ForceSource = Literal["wrench", "joint_torque"]
SIMULATED: Final = "simulation"
"""The ``source`` fact of a session `phri record` simulated."""


def force_source(s: SessionStreams) -> ForceSource:
    """What the force panel shows: ``"joint_torque"`` (‖τ_H‖) for a session whose wrench is
    absent or all zero but whose human joint torques are not (an imported study session: the
    studies logged τ_H only), else ``"wrench"`` (‖F_H‖). A simulated session (fact ``source``
    = ``simulation``) always has a wrench, zero until the human first pushes, and a noisy τ_H."""
    if s.facts.get("source") == SIMULATED:
        return "wrench"
    wrench = s.wrench_ee_N
    no_wrench = not wrench.size or not np.any(np.nan_to_num(wrench))
    has_torque = bool(s.tau_human_Nm.size) and bool(np.any(np.nan_to_num(s.tau_human_Nm)))
    return "joint_torque" if no_wrench and has_torque else "wrench"


def joint_torque_entity(part: str) -> str:
    """Plot entity of the ‖τ_H‖ panel: ``part`` is ``total`` or ``joint_1`` .. ``joint_7``."""
    return f"{PLOTS_ROOT}/force/tau_human/{part}"


def send_force(rec: rr.RecordingStream, s: SessionStreams) -> None:
    """Human force arrows at the EE and the force magnitude plot; for a session without a
    wrench (`force_source`) the joint torque plots (`send_joint_torque`) instead."""
    if force_source(s) == "joint_torque":
        send_joint_torque(rec, s)
        return
    if not s.wrench_t_ns.size:
        return
    force = s.wrench_ee_N[:, :3]
    origins = _interp_rows(s.wrench_t_ns, s.ee_t_ns, s.ee_pos_world_m)
    entity = f"{WORLD_ROOT}/human/force"
    in_world(rec, entity)
    rec.log(entity, rr.Arrows3D.from_fields(colors=[COLORS["force"]], radii=0.004), static=True)
    rec.send_columns(
        entity,
        indexes=[time_column(s.wrench_t_ns)],
        columns=rr.Arrows3D.columns(vectors=force * FORCE_ARROW_M_PER_N, origins=origins),
    )
    plot = f"{PLOTS_ROOT}/force/magnitude"
    rec.log(plot, rr.SeriesLines(colors=[COLORS["force"]], names=["|F_H| (N)"]), static=True)
    rec.send_columns(
        plot,
        indexes=[time_column(s.wrench_t_ns)],
        columns=rr.Scalars.columns(scalars=np.linalg.norm(force, axis=1)),
    )


def send_joint_torque(rec: rr.RecordingStream, s: SessionStreams) -> None:
    """‖τ_H‖ (Euclidean over the joints) and abs(τ_H,j) per joint, N·m, at every
    /human/joint_torque sample (an imported session's rows without interaction are 0)."""
    if not s.tau_human_t_ns.size:
        return
    tau = s.tau_human_Nm
    series = [("total", "‖τ_H‖ (N·m)", np.linalg.norm(tau, axis=1), COLORS["force"], 2.0)]
    for j in range(tau.shape[1]):
        color = LEARNER_PALETTE[j % len(LEARNER_PALETTE)]
        name = f"|τ_H| joint {j + 1} (N·m)"
        series.append((f"joint_{j + 1}", name, np.abs(tau[:, j]), color, 1.0))
    for part, name, values, color, width in series:
        entity = joint_torque_entity(part)
        rec.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[width]), static=True)
        rec.send_columns(
            entity,
            indexes=[time_column(s.tau_human_t_ns)],
            columns=rr.Scalars.columns(scalars=values),
        )


def send_hand(rec: rr.RecordingStream, s: SessionStreams) -> None:
    """Measured hand points, predicted hand with its 2σ ellipsoid, and the horizon."""
    if s.hand_measured_t_ns.size:
        entity = f"{WORLD_ROOT}/human/hand_measured"
        in_world(rec, entity)
        rec.log(
            entity,
            rr.Points3D.from_fields(colors=[COLORS["hand_measured"]], radii=0.012),
            static=True,
        )
        rec.send_columns(
            entity,
            indexes=[time_column(s.hand_measured_t_ns)],
            columns=rr.Points3D.columns(positions=s.hand_measured_world_m),
        )
    if s.hand_predicted_t_ns.size:
        half, quat = ellipsoids_2sigma(s.hand_cov_world_m2)
        entity = f"{WORLD_ROOT}/human/hand_predicted"
        in_world(rec, entity)
        rec.log(
            entity,
            rr.Ellipsoids3D.from_fields(
                colors=[COLORS["hand_predicted"]], fill_mode=rr.components.FillMode.Solid
            ),
            static=True,
        )
        rec.send_columns(
            entity,
            indexes=[time_column(s.hand_predicted_t_ns)],
            columns=rr.Ellipsoids3D.columns(
                centers=s.hand_predicted_world_m, half_sizes=half, quaternions=quat
            ),
        )
    send_paths(rec, f"{WORLD_ROOT}/human/hand_horizon", s.hand_horizon, COLORS["horizon"], 0.003)


def ellipsoids_2sigma(cov: F64) -> tuple[F64, F64]:
    """Half sizes (M, 3) m and orientations (M, 4) xyzw of the 2σ ellipsoids of covariances
    (M, 3, 3) m² (principal axes = eigenvectors, half size = 2·sqrt(eigenvalue))."""
    if not len(cov):
        return np.zeros((0, 3)), np.zeros((0, 4))
    sym = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    eigval, eigvec = np.linalg.eigh(np.nan_to_num(sym))
    det = np.linalg.det(eigvec)
    eigvec[:, :, 2] *= np.where(det < 0, -1.0, 1.0)[:, None]
    return 2.0 * np.sqrt(np.clip(eigval, 0.0, None)), matrix_to_quat(eigvec)


def matrix_to_quat(rot: F64) -> F64:
    """Unit quaternions (M, 4) xyzw of rotation matrices (M, 3, 3), by the largest of the
    trace and the diagonal (Shepperd's method, as scipy's ``Rotation.from_matrix``)."""
    m = np.asarray(rot, dtype=np.float64)
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    trace = diag.sum(axis=1)
    pick = np.concatenate([diag, trace[:, None]], axis=1).argmax(axis=1)
    q = np.empty((len(m), 4))
    w = pick == 3
    q[w] = np.stack(
        [
            m[w, 2, 1] - m[w, 1, 2],
            m[w, 0, 2] - m[w, 2, 0],
            m[w, 1, 0] - m[w, 0, 1],
            1.0 + trace[w],
        ],
        axis=1,
    )
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        rows = pick == i
        q[rows, i] = 1.0 - trace[rows] + 2.0 * m[rows, i, i]
        q[rows, j] = m[rows, j, i] + m[rows, i, j]
        q[rows, k] = m[rows, k, i] + m[rows, i, k]
        q[rows, 3] = m[rows, k, j] - m[rows, j, k]
    out: F64 = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


def quat_to_matrix(quat: Sequence[float]) -> F64:
    """The rotation matrix (3, 3) of a quaternion xyzw (normalised first)."""
    x, y, z, w = np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def send_paths(
    rec: rr.RecordingStream,
    entity: str,
    paths: TimedPaths,
    color: tuple[int, int, int, int],
    radius: float,
) -> None:
    """One line strip per row of ``paths`` (the latest row is shown at any time)."""
    kept = [i for i, p in enumerate(paths.paths) if len(p) >= 2]
    if not kept:
        return
    in_world(rec, entity)
    rec.log(entity, rr.LineStrips3D.from_fields(colors=[color], radii=radius), static=True)
    rec.send_columns(
        entity,
        indexes=[time_column(paths.t_ns[kept])],
        columns=rr.LineStrips3D.columns(strips=[paths.paths[i] for i in kept]),
    )


def send_plans(rec: rr.RecordingStream, s: SessionStreams) -> None:
    """Planned, deformed and executed EE paths as three coloured line strips."""
    for kind in ("planned", "deformed"):
        if kind in s.plans:
            send_paths(rec, f"{WORLD_ROOT}/paths/{kind}", s.plans[kind], COLORS[kind], 0.005)
    send_paths(rec, f"{WORLD_ROOT}/paths/executed", executed_path(s), COLORS["executed"], 0.006)


def executed_path(s: SessionStreams) -> TimedPaths:
    """The EE path so far, one row every `EXECUTED_PATH_PERIOD_NS` (points decimated alike)."""
    t, p = s.ee_t_ns, s.ee_pos_world_m
    if t.size < 2:
        return TimedPaths(np.zeros(0, np.int64), [])
    marks = np.arange(int(t[0]), int(t[-1]) + 1, EXECUTED_PATH_PERIOD_NS // 10)
    idx = np.unique(np.append(np.clip(np.searchsorted(t, marks), 0, t.size - 1), t.size - 1))
    rows = np.arange(int(t[0]) + EXECUTED_PATH_PERIOD_NS, int(t[-1]) + 1, EXECUTED_PATH_PERIOD_NS)
    rows = np.append(rows, t[-1]) if not rows.size or rows[-1] != t[-1] else rows
    paths = [p[idx[t[idx] <= r]] for r in rows]
    return TimedPaths(rows.astype(np.int64), paths)


def send_scene(rec: rr.RecordingStream, scene: Scene) -> None:
    """Static task scene: table top, keep-out zone, the human, start and goal poses."""
    root = f"{WORLD_ROOT}/scene"
    z = scene.table_height_world_m
    _static(
        rec,
        f"{root}/table",
        rr.Boxes3D(
            centers=[[0.45, 0.0, z - 0.01]],
            half_sizes=[[0.65, 0.8, 0.01]],
            colors=[COLORS["table"]],
            fill_mode=rr.components.FillMode.Solid,
            labels=["table"],
        ),
    )
    if scene.keepout_center_world_m is not None:
        cx, cy, _ = scene.keepout_center_world_m
        height = 0.5
        _static(
            rec,
            f"{root}/keepout",
            rr.Cylinders3D(
                centers=[[cx, cy, z + height / 2]],
                lengths=[height],
                radii=[scene.keepout_radius_m],
                colors=[COLORS["keepout"]],
                fill_mode=rr.components.FillMode.Solid,
                labels=["keep-out"],
            ),
        )
    _static(
        rec,
        f"{root}/human",
        rr.Ellipsoids3D(
            centers=[scene.human_center_world_m],
            half_sizes=[[0.15, 0.15, 0.25]],
            colors=[COLORS["human"]],
            labels=["human"],
        ),
    )
    for name, pos, quat in (
        ("start", scene.start_ee_pos_world_m, scene.start_ee_quat_world_xyzw),
        ("goal", scene.goal_ee_pos_world_m, scene.goal_ee_quat_world_xyzw),
    ):
        axes = quat_to_matrix(quat).T * 0.1
        _static(
            rec,
            f"{root}/{name}",
            rr.Arrows3D(
                origins=[pos] * 3,
                vectors=axes,
                colors=[(220, 40, 40), (40, 200, 40), (40, 80, 230)],
                labels=[name, "", ""],
                radii=0.004,
            ),
        )
    if scene.goal_pos_world_m is not None:
        _static(
            rec,
            f"{root}/cartesian_goal",
            rr.Points3D(
                [scene.goal_pos_world_m],
                radii=0.02,
                colors=[COLORS["goal"]],
                labels=["goal"],
            ),
        )


@dataclass(frozen=True)
class ThetaSeries:
    """θ̂(t) of one learner: ``name`` (entity path part), ``label`` (legend), t_ns (K,),
    theta (K, F) in the task's feature order (cost form)."""

    name: str
    label: str
    t_ns: I64
    theta: F64


def send_thetas(
    rec: rr.RecordingStream,
    features: Sequence[str],
    series: Sequence[ThetaSeries],
    theta_star: F64 | None,
    t_range_ns: tuple[int, int],
) -> None:
    """θ̂(t) per feature and learner, with θ* as a flat reference line over ``t_range_ns``."""
    for f, feature in enumerate(features):
        root = f"{PLOTS_ROOT}/theta/{rr.escape_entity_path_part(feature)}"
        for k, one in enumerate(series):
            if not one.t_ns.size or one.theta.ndim != 2 or one.theta.shape[1] <= f:
                continue
            entity = f"{root}/{rr.escape_entity_path_part(one.name)}"
            color = LEARNER_PALETTE[k % len(LEARNER_PALETTE)]
            rec.log(entity, rr.SeriesLines(colors=[color], names=[one.label]), static=True)
            rec.send_columns(
                entity,
                indexes=[time_column(one.t_ns)],
                columns=rr.Scalars.columns(scalars=one.theta[:, f]),
            )
        if theta_star is not None and f < len(theta_star):
            entity = f"{root}/true"
            rec.log(
                entity,
                rr.SeriesLines(colors=[COLORS["true"]], names=[f"θ* {feature}"], widths=[1.0]),
                static=True,
            )
            t = np.array(sorted(set(t_range_ns)), dtype=np.int64)
            rec.send_columns(
                entity,
                indexes=[time_column(t)],
                columns=rr.Scalars.columns(scalars=np.full(t.size, theta_star[f])),
            )


def send_events(rec: rr.RecordingStream, events: Sequence[tuple[int, dict[str, Any]]]) -> None:
    """Events as a text log (markers on the timeline): corrections, replans, goal reached, and
    an option learner's advice (/human/advice)."""
    if not events:
        return
    text, level = [], []
    for _, event in events:
        kind = str(event.get("kind", "event"))
        detail = ", ".join(
            f"{k}={v}" for k, v in sorted(event.items()) if k not in ("kind", "t_ns")
        )
        text.append(f"{kind} {detail}".strip())
        level.append("WARN" if kind.startswith("correction") else "INFO")
    rec.send_columns(
        "/events/log",
        indexes=[time_column(np.array([t for t, _ in events], dtype=np.int64))],
        columns=rr.TextLog.columns(text=text, level=level),
    )


def send_info(rec: rr.RecordingStream, markdown: str) -> None:
    rec.log("/session/info", rr.TextDocument(markdown, media_type="text/markdown"), static=True)


def _static(rec: rr.RecordingStream, entity: str, archetype: Any) -> None:
    in_world(rec, entity)
    rec.log(entity, archetype, static=True)


def _interp_rows(t: I64, t_src: I64, values: F64) -> F64:
    if not t_src.size:
        return np.zeros((t.size, values.shape[1] if values.ndim == 2 else 3))
    return np.stack([np.interp(t, t_src, values[:, j]) for j in range(values.shape[1])], axis=1)
