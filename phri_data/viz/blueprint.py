"""The default layout of `phri view`: the 3D scene left; force, θ̂ and metadata right."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Final

import rerun.blueprint as rrb

from phri_data.viz.layers import PLOTS_ROOT, WORLD_FRAME, ForceSource
from phri_data.viz.timeline import TIMELINE

FORCE_PANEL_NAMES: Final[Mapping[ForceSource, str]] = {
    "wrench": "human force |F_H| (N)",
    "joint_torque": "human joint torque ‖τ_H‖ (N·m)",
}
"""Title of the force panel by `phri_data.viz.layers.force_source`."""


def default_blueprint(features: Sequence[str], force: ForceSource = "wrench") -> rrb.Blueprint:
    """3D view in the ``world`` frame (arm from the URDF and /tf, force, hand, paths, scene),
    the force panel (‖F_H‖ in N, or ‖τ_H‖ in N·m for a session without a wrench: ``force``),
    one θ̂ plot per feature (every learner + θ*), the session facts and the event log (events
    and feedback: everything under ``/events``); the time panel opens on the session-time
    duration timeline (`TIMELINE`, s)."""
    theta_views = [
        rrb.TimeSeriesView(origin=f"{PLOTS_ROOT}/theta/{f}", name=f"θ̂ {f}") for f in features
    ]
    plots: list[rrb.View | rrb.Container] = [
        rrb.TimeSeriesView(origin=f"{PLOTS_ROOT}/force", name=FORCE_PANEL_NAMES[force]),
        *theta_views,
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="/",
                name="session",
                spatial_information=rrb.SpatialInformation(target_frame=WORLD_FRAME),
            ),
            rrb.Vertical(
                *plots,
                rrb.Horizontal(
                    rrb.TextDocumentView(origin="/session/info", name="session"),
                    rrb.TextLogView(origin="/events", name="events"),
                ),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )
