"""The default layout of `phri view`: the 3D scene left; force, θ̂ and metadata right."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from phri_data.viz.layers import PLOTS_ROOT, WORLD_FRAME


def default_blueprint(features: Sequence[str]) -> rrb.Blueprint:
    """3D view in the ``world`` frame (arm from the URDF and /tf, force, hand, paths, scene),
    the force magnitude plot, one θ̂ plot per feature (every learner + θ*), the session facts
    and the event log."""
    theta_views = [
        rrb.TimeSeriesView(origin=f"{PLOTS_ROOT}/theta/{f}", name=f"θ̂ {f}") for f in features
    ]
    plots: list[rrb.View | rrb.Container] = [
        rrb.TimeSeriesView(origin=f"{PLOTS_ROOT}/force", name="human force |F_H| (N)"),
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
        collapse_panels=False,
    )
