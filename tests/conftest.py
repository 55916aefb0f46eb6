"""Shared test fixtures: paths to the real study logs in ../shared (never copied into the repo)."""

from __future__ import annotations

import os

# Before numpy is imported: one BLAS thread per process, as the CLI sets (phri_data.cli.main);
# the planner's small solves only spin a second thread, and process pools oversubscribe.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("RERUN_ANALYTICS", "0")

from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import NoReturn  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from phri_data.schema.feedback import Feedback  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATASETS = Path(
    os.environ.get("PHRI_SHARED_DATASETS", REPO_ROOT.parent / "shared" / "datasets")
)


SPREAD_FILES = frozenset({"test_extreme_values.py"})
"""Test files whose tests the two xdist workers share (thousands of independent CLI cases behind
one cheap module fixture); every other file runs on one worker, so that its module fixtures
are built once (``--dist loadgroup``, README)."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Group each test with its file for ``--dist loadgroup``, except the `SPREAD_FILES`."""
    for item in items:
        if item.path.name not in SPREAD_FILES:
            item.add_marker(pytest.mark.xdist_group(item.path.relative_to(REPO_ROOT).as_posix()))


@pytest.fixture(scope="session")
def shared_datasets() -> Path:
    """The folder holding iact_corl2017/ and iact_hri2018/ (skips if absent)."""
    if not (SHARED_DATASETS / "iact_corl2017").is_dir():
        pytest.skip(f"study logs not found under {SHARED_DATASETS}")
    return SHARED_DATASETS


def missing_tool(reason: str) -> NoReturn:
    """Skip a test whose outside tool (browser, Node.js, npm packages) is missing, but fail
    where CI demands every tool (``PHRI_REQUIRE_TEST_TOOLS=1``, set by ``.ci/run``)."""
    if os.environ.get("PHRI_REQUIRE_TEST_TOOLS") == "1":
        pytest.fail(f"PHRI_REQUIRE_TEST_TOOLS=1 but {reason}")
    pytest.skip(reason)


@pytest.fixture(name="missing_tool", scope="session")
def missing_tool_fixture() -> Callable[[str], NoReturn]:
    """`missing_tool` as a fixture, for test modules outside this folder's imports."""
    return missing_tool


@pytest.fixture(scope="session")
def corl_small(shared_datasets: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small real CoRL 2017 import: participants 0–2, cup and table, both conditions (24
    sessions)."""
    from phri_data.importers import IMPORTERS
    from phri_data.importers.run import import_study

    out = tmp_path_factory.mktemp("corl-small") / "ds"
    import_study(
        IMPORTERS.get("iact-corl2017")(),
        shared_datasets / "iact_corl2017",
        out,
        only=["corl2017-p0[0-2]-cup-*", "corl2017-p0[0-2]-table-*"],
    )
    return out


def make_feedback(seed: int = 0, n_features: int = 4) -> list[Feedback]:
    """Hand-built feedback records of every kind (two comparisons, a demonstration, an e-stop)
    with random finite values, in feedback-time order; a waypoint path may be empty."""
    from phri_data.schema.feedback import ComparisonRecord, DemonstrationRecord, EStopRecord

    rng = np.random.default_rng(seed)

    def path(
        t0_ns: int, w: int
    ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
        t = t0_ns + np.arange(w, dtype=np.int64) * 250_000_000
        return rng.normal(size=(w, 7)), t, rng.normal(size=(w, 3))

    def comparison(index: int, t_ns: int, w_a: int, w_b: int) -> ComparisonRecord:
        qa, ta, ea = path(t_ns, w_a)
        qb, tb, eb = path(t_ns, w_b)
        return ComparisonRecord(
            index=index,
            t_ns=t_ns,
            response_time_ns=1_500_000_001 + index,
            query=("random", "active")[index % 2],
            chosen=index % 2,
            waypoints_a_rad=qa,
            waypoint_t_a_ns=ta,
            ee_path_a_world_m=ea,
            phi_a=rng.normal(size=n_features),
            waypoints_b_rad=qb,
            waypoint_t_b_ns=tb,
            ee_path_b_world_m=eb,
            phi_b=rng.normal(size=n_features) * 1e-300,
        )

    q, t, ee = path(2_000_000_000, 13)
    demo = DemonstrationRecord(
        index=0,
        t_start_ns=2_000_000_000,
        t_end_ns=int(t[-1]),
        waypoints_rad=q,
        waypoint_t_ns=t,
        ee_path_world_m=ee,
        phi=rng.normal(size=n_features),
    )
    stop = EStopRecord(
        index=0,
        t_ns=6_000_000_007,
        reason="keep-out",
        q_rad=rng.normal(size=7),
        ee_pos_world_m=rng.normal(size=3),
    )
    return [demo, stop, comparison(0, 8_000_000_000, 21, 17), comparison(1, 11_000_000_000, 0, 5)]


@pytest.fixture(name="make_feedback", scope="session")
def make_feedback_fixture() -> Callable[..., list[Feedback]]:
    """`make_feedback` as a fixture (records of every feedback kind, built by hand)."""
    return make_feedback
