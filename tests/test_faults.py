"""`phri_data.faults`: parsing PHRI_FAULT, counting occurrences, the kill itself, the log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from phri_data.errors import ConfigError
from phri_data.faults import FAULT_ENV, FAULT_LOG_ENV, NO_FAULTS, STAGES, Faults, Stage


def test_unset_environment_gives_an_inert_object() -> None:
    faults = Faults.from_env({})
    assert not faults.active and faults.stage is None
    for stage in STAGES:
        faults.reach(stage, "x")  # no kill, no log
        NO_FAULTS.reach(stage, "x")


@pytest.mark.parametrize(
    ("spec", "stage", "nth"),
    [("before-manifest", Stage.BEFORE_MANIFEST, 1), ("mcap-chunk:3", Stage.MCAP_CHUNK, 3)],
)
def test_spec_is_parsed(spec: str, stage: Stage, nth: int) -> None:
    faults = Faults.from_env({FAULT_ENV: spec})
    assert (faults.stage, faults.nth, faults.active) == (stage, nth, True)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("before-manifets", "unknown stage 'before-manifets'"),
        ("tmp-written:0", "must be >= 1, got 0"),
        ("tmp-written:x", "'x' is not an occurrence number"),
    ],
)
def test_bad_spec_is_a_config_error(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        Faults.from_env({FAULT_ENV: spec})
    assert FAULT_ENV in str(err.value)


def test_log_lists_every_stage_reached(tmp_path: Path) -> None:
    log = tmp_path / "stages"
    faults = Faults.from_env({FAULT_LOG_ENV: str(log)})
    faults.reach(Stage.TMP_WRITTEN, tmp_path / "a.parquet")
    faults.reach(Stage.AFTER_MANIFEST, "dataset.json")
    assert log.read_text().splitlines() == [
        f"tmp-written {tmp_path / 'a.parquet'}",
        "after-manifest dataset.json",
    ]


def test_kills_at_the_nth_occurrence_only() -> None:
    """Other stages and earlier occurrences pass; the n-th occurrence is a SIGKILL."""
    code = (
        "import sys\n"
        "from phri_data.faults import Faults, Stage\n"
        "f = Faults(Stage.BEFORE_RENAME, 2)\n"
        "f.reach(Stage.AFTER_RENAME); f.reach(Stage.BEFORE_RENAME)\n"
        "print('first passed', flush=True)\n"
        "f.reach(Stage.BEFORE_RENAME)\n"
        "print('second passed', flush=True)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == -9, r.stderr
    assert r.stdout == "first passed\n"


def test_a_copy_for_a_pool_worker_counts_from_zero() -> None:
    code = (
        "import pickle\n"
        "from phri_data.faults import Faults, Stage\n"
        "f = Faults(Stage.MCAP_CHUNK, 2)\n"
        "f.reach(Stage.MCAP_CHUNK)\n"
        "pickle.loads(pickle.dumps(f)).reach(Stage.MCAP_CHUNK)\n"
        "print('the copy counted from zero', flush=True)\n"
        "f.reach(Stage.MCAP_CHUNK)\n"
        "print('the original did not count', flush=True)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == -9, r.stderr
    assert r.stdout == "the copy counted from zero\n"
