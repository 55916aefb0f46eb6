"""`phri record` end to end: files Rerun and DuckDB accept, determinism, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import duckdb
import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import rerun_cli, rrd_columns, run_cli, tree_bytes
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from phri_data.cli.main import main
from phri_data.robot.description import LINK_NAMES
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.manifest import read_manifest

RECORD = [
    "record",
    "--task",
    "table",
    "--learner",
    "map",
    "--human",
    "rational",
    "--sessions",
    "2",
    "--seed",
    "3",
    "--duration",
    "3",
    "--quiet",
]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("a") / "ds"
    assert main([*RECORD, "--out", str(out)]) == 0
    return out


def _mcaps(dataset: Path) -> list[Path]:
    return sorted((dataset / "sessions").glob("*.mcap"))


def test_manifest_lists_every_file_with_its_hash(dataset: Path) -> None:
    manifest = read_manifest(dataset)
    assert manifest.format_version == FORMAT_VERSION
    assert manifest.sessions == ("table-map-rational-s3-0000", "table-map-rational-s3-0001")
    on_disk = {
        p.relative_to(dataset).as_posix()
        for p in dataset.rglob("*")
        if p.is_file() and p.name != "dataset.json" and p.name != "files.parquet"
    }
    assert set(manifest.files) == on_disk
    import hashlib

    for rel, entry in manifest.files.items():
        assert hashlib.sha256((dataset / rel).read_bytes()).hexdigest() == entry.sha256


def test_rerun_mcap_check_passes(dataset: Path) -> None:
    for path in _mcaps(dataset):
        result = rerun_cli("mcap", "check", path)
        assert result.returncode == 0, result.stdout + result.stderr


def test_rerun_convert_has_robot_geometry_transforms_and_scalars(
    dataset: Path, tmp_path: Path
) -> None:
    rrd = tmp_path / "s.rrd"
    result = rerun_cli("mcap", "convert", _mcaps(dataset)[0], "-o", rrd)
    assert result.returncode == 0, result.stderr
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    columns = rrd_columns(rrd)
    for link in LINK_NAMES:
        geometry = {c for e, c in columns if f"/visual_geometries/{link}/" in e}
        assert any(c.startswith(("Cylinders3D:", "Ellipsoids3D:", "Boxes3D:")) for c in geometry), (
            link
        )
    assert ("/tf", "Transform3D:child_frame") in columns
    assert ("/tf", "Transform3D:quaternion") in columns
    assert ("/joint_states/position", "Scalars:scalars") in columns
    assert ("/learner/theta", "Scalars:scalars") in columns


def test_parquet_equals_mcap(dataset: Path) -> None:
    mcap_path = _mcaps(dataset)[0]
    sid = mcap_path.stem
    steps = pq.read_table(dataset / "tables" / "steps" / f"{sid}.parquet")

    def column(name: str) -> np.ndarray:
        return np.array(steps.column(name).to_pylist())

    decoded: dict[str, list[list[float]]] = {}
    times: dict[str, list[int]] = {}
    extract = {
        "/joint_states": lambda m: [*m.position, *m.velocity, *m.effort],
        "/human/joint_torque": lambda m: list(m.effort),
        "/human/wrench": lambda m: [
            m.wrench.force.x,
            m.wrench.force.y,
            m.wrench.force.z,
            m.wrench.torque.x,
            m.wrench.torque.y,
            m.wrench.torque.z,
        ],
        "/ee_pose": lambda m: [
            m.pose.position.x,
            m.pose.position.y,
            m.pose.position.z,
            m.pose.orientation.x,
            m.pose.orientation.y,
            m.pose.orientation.z,
            m.pose.orientation.w,
        ],
    }
    with mcap_path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(topics=list(extract)):
            decoded.setdefault(channel.topic, []).append(extract[channel.topic](msg))
            times.setdefault(channel.topic, []).append(message.log_time)
    for topic in extract:
        np.testing.assert_array_equal(np.array(times[topic]), column("t_ns"))
    np.testing.assert_array_equal(
        np.array(decoded["/joint_states"]),
        np.hstack([column("q_rad"), column("qd_rad_s"), column("tau_cmd_Nm")]),
    )
    np.testing.assert_array_equal(np.array(decoded["/human/joint_torque"]), column("tau_human_Nm"))
    np.testing.assert_array_equal(np.array(decoded["/human/wrench"]), column("wrench_ee_N"))
    np.testing.assert_array_equal(
        np.array(decoded["/ee_pose"]),
        np.hstack([column("ee_pos_world_m"), column("ee_quat_world_xyzw")]),
    )
    with duckdb.connect() as con:
        n, effort = con.execute(
            "SELECT count(*), sum(effort_l2_Nm) FROM read_parquet(?)",
            [str(dataset / "tables" / "sessions.parquet")],
        ).fetchone()
        n_steps = con.execute(
            "SELECT count(*) FROM read_parquet(?)",
            [str(dataset / "tables" / "steps" / "*.parquet")],
        ).fetchone()[0]
    assert n == 2 and np.isfinite(effort)
    assert n_steps == 2 * 3000
    metadata = {}
    with mcap_path.open("rb") as f:
        for record in make_reader(f).iter_metadata():
            metadata = record.metadata
    assert metadata["session_id"] == sid
    assert json.loads(metadata["theta_star"]) == [1.0, 1.0]


def test_same_seed_is_byte_identical_for_jobs_1_and_2(dataset: Path, tmp_path: Path) -> None:
    other = tmp_path / "b" / "ds"
    assert main([*RECORD, "--out", str(other), "--jobs", "2"]) == 0
    assert tree_bytes(dataset) == tree_bytes(other)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--task", "nope"], "unknown task 'nope'"),
        (["--task", "cup", "--learner", "nope"], "unknown learner 'nope'"),
        (["--task", "cup", "--human", "nope"], "unknown human 'nope'"),
        (["--task", "cup", "--sessions", "-1"], "--sessions"),
        (["--task", "cup", "--duration", "nan"], "--duration"),
        (["--task", "cup", "--duration", "-2"], "--duration"),
        (["--task", "cup", "--sessions", "abc"], "sessions"),
        (["--task", "cup", "--human-param", "max_force_N=nan"], "max_force_N"),
        (["--task", "cup", "--learner", "map", "--learner-param", "foo=1"], "does not take"),
        (["--task", "cup", "--learner", "map", "--learner-param", "mu=-1"], "mu"),
        (["--task", "transport", "--learner", "gp-q", "--combine", "nope"], "combine"),
        (["--task", "transport", "--learner", "map"], "does not apply"),
        (["--task", "cup", "--profile", "nope"], "--profile 'nope': choose one of corl2017"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: list[str], needle: str
) -> None:
    out = tmp_path / "out"
    result = run_cli(capsys, "record", *args, "--out", str(out), "--quiet")
    assert result.code == 2
    assert needle in result.err
    assert len(result.err.strip().splitlines()) == 1
    assert not out.exists()


def test_non_empty_out_needs_overwrite(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = run_cli(capsys, "record", "--task", "cup", "--out", str(out), "--quiet")
    assert result.code == 2 and "not empty" in result.err
    result = run_cli(capsys, "record", "--task", "cup", "--out", str(out), "--overwrite", "--quiet")
    assert result.code == 2 and "not a phri-data dataset" in result.err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_list_commands(capsys: pytest.CaptureFixture[str]) -> None:
    for kind, expected in (
        ("tasks", {"cup", "table", "laptop", "human", "transport", "reach"}),
        ("learners", {"none", "map"}),
        ("humans", {"rational", "oracle", "novice"}),
        ("profiles", {"dense", "corl2017"}),
    ):
        result = run_cli(capsys, "list", kind)
        assert result.code == 0
        names = {line.split()[0] for line in result.out.splitlines()}
        assert expected <= names
    assert run_cli(capsys, "list", "widgets").code == 2


def test_rl_learner_with_a_combination_mode(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "tr"
    result = run_cli(
        capsys,
        "record",
        "--task",
        "transport",
        "--learner",
        "gp-q",
        "--combine",
        "control-sharing",
        "--duration",
        "2",
        "--out",
        str(out),
        "--quiet",
    )
    assert result.code == 0, result.err
    row = pq.read_table(out / "tables" / "sessions.parquet").to_pylist()[0]
    assert json.loads(row["config_json"])["learner_params"] == {"combine": "control-sharing"}
