"""`phri view`: the .rrd of a session verifies, holds every layer `phri view` adds, and puts
the arm and the layers on one duration timeline in session seconds (read back with
rerun-sdk's chunk API)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from helpers import rerun_cli, rrd_columns, rrd_rows, run_cli, tree_bytes
from rrd_read import blueprint_values, index_types, recording_chunks, series, timeline_range_s

from phri_data.cli.main import main
from phri_data.evaluators.outputs import THETAS_FILE
from phri_data.robot.description import JOINT_NAMES
from phri_data.store.mcapfile.recovery import recover_mcap
from phri_data.store.mcapfile.scan import scan_mcap
from phri_data.viz.blueprint import FORCE_PANEL_NAMES
from phri_data.viz.layers import joint_torque_entity
from phri_data.viz.timeline import TIMELINE

SESSION = "cup-map-rational-s0-0000"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("view") / "ds"
    code = main(
        [
            "record",
            "--task",
            "cup",
            "--learner",
            "map",
            "--sessions",
            "1",
            "--duration",
            "6",
            "--seed",
            "0",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    return out


@pytest.fixture(scope="module")
def evaluation(dataset: Path) -> Path:
    out = dataset.parent / "eval"
    code = main(
        [
            "evaluate",
            str(dataset),
            "--learners",
            "map,qmdp,none",
            "--mode",
            "replay",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    return out


def _mcap(dataset: Path) -> Path:
    return dataset / "sessions" / f"{SESSION}.mcap"


DURATION = pa.duration("ns")
MARGIN_S = 0.01
ARM = ("/tf", "/joint_states/position", "/ee_pose")


def _duration_s(mcap: Path) -> float:
    """The session's duration (s) from its own metadata record."""
    return float(scan_mcap(mcap, []).metadata["session"]["duration_s"])


def _assert_one_session_axis(rrd: Path, mcap: Path, entities: tuple[str, ...]) -> None:
    """Every temporal entity is on `TIMELINE` only, a duration timeline spanning the session
    (0 .. duration_s, within `MARGIN_S`); ``entities`` are among them; the viewer opens on it."""
    chunks = recording_chunks(rrd)
    timelines = index_types(chunks)
    for entity in entities:
        assert entity in timelines, entity
    wrong = {e: t for e, t in timelines.items() if t != {TIMELINE: DURATION}}
    assert not wrong, wrong
    first, last = timeline_range_s(chunks, TIMELINE)
    assert 0.0 <= first <= MARGIN_S
    assert abs(last - _duration_s(mcap)) <= MARGIN_S, (last, _duration_s(mcap))
    assert blueprint_values(rrd, "TimePanelBlueprint:timeline") == [TIMELINE]


def test_saved_rrd_verifies_and_has_every_layer(
    dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "s.rrd"
    before = tree_bytes(dataset)
    res = run_cli(capsys, "view", str(_mcap(dataset)), "--save", str(rrd))
    assert res.code == 0, res.err
    assert str(rrd) in res.out
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    cols = rrd_columns(rrd)
    expected = {
        ("/world/human/force", "Arrows3D:vectors"),
        ("/world/human/force", "Arrows3D:origins"),
        ("/plots/force/magnitude", "Scalars:scalars"),
        ("/world/human/hand_measured", "Points3D:positions"),
        ("/world/human/hand_predicted", "Ellipsoids3D:half_sizes"),
        ("/world/human/hand_predicted", "Ellipsoids3D:centers"),
        ("/world/human/hand_horizon", "LineStrips3D:strips"),
        ("/world/paths/planned", "LineStrips3D:strips"),
        ("/world/paths/deformed", "LineStrips3D:strips"),
        ("/world/paths/executed", "LineStrips3D:strips"),
        ("/world/scene/table", "Boxes3D:half_sizes"),
        ("/world/scene/start", "Arrows3D:vectors"),
        ("/world/scene/goal", "Arrows3D:vectors"),
        ("/plots/theta/cup/recorded", "Scalars:scalars"),
        ("/plots/theta/cup/true", "Scalars:scalars"),
        ("/events/log", "TextLog:text"),
        ("/session/info", "TextDocument:text"),
        ("/tf", "Transform3D:quaternion"),
    }
    assert expected <= cols, sorted(expected - cols)
    views = {c for e, c in cols if e.startswith("/view/")}
    assert ("/viewport", "ViewportBlueprint:root_container") in cols  # the default layout
    assert "SpatialInformation:target_frame" in views and "ViewBlueprint:space_origin" in views
    geometry = {c for e, c in cols if e.startswith("/j2s7s300/visual_geometries/")}
    assert {"Cylinders3D:radii", "Ellipsoids3D:half_sizes"} <= geometry
    rows = rrd_rows(rrd)
    n_wrench = len(scan_mcap(_mcap(dataset), ["/human/wrench"]).messages["/human/wrench"])
    assert rows[("/world/human/force", "Arrows3D:vectors")] == n_wrench
    assert tree_bytes(dataset) == before


def test_arm_and_layers_share_one_duration_axis(
    dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "t.rrd"
    res = run_cli(capsys, "view", str(_mcap(dataset)), "--save", str(rrd))
    assert res.code == 0, res.err
    layers = (
        "/world/human/force",
        "/plots/force/magnitude",
        "/world/human/hand_measured",
        "/world/human/hand_predicted",
        "/world/paths/executed",
        "/plots/theta/cup/recorded",
        "/plots/theta/cup/true",
        "/events/log",
    )
    _assert_one_session_axis(rrd, _mcap(dataset), ARM + layers)
    chunks = recording_chunks(rrd)
    steps = pq.read_table(dataset / "tables" / "steps" / f"{SESSION}.parquet")
    t_steps = steps["t_ns"].to_numpy()
    # Rerun's importer (arm) and phri view (force) put a 1 kHz sample at the same time
    t_ee, _ = series(chunks, "/ee_pose", "InstancePoses3D:translations", TIMELINE)
    t_force, _ = series(chunks, "/world/human/force", "Arrows3D:vectors", TIMELINE)
    np.testing.assert_array_equal(t_ee, t_steps)
    np.testing.assert_array_equal(t_force, t_steps)
    t_tf, _ = series(chunks, "/tf", "Transform3D:quaternion", TIMELINE)
    assert t_tf.size and set(t_tf.tolist()) <= set(t_steps.tolist())
    assert FORCE_PANEL_NAMES["wrench"] in blueprint_values(rrd, "ViewBlueprint:display_name")


def test_evaluation_adds_one_theta_series_per_learner(
    dataset: Path, evaluation: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "e.rrd"
    res = run_cli(
        capsys,
        "view",
        str(dataset),
        "--session",
        SESSION,
        "--evaluation",
        str(evaluation),
        "--save",
        str(rrd),
    )
    assert res.code == 0, res.err
    assert "map (replay)" in res.out and "qmdp (replay)" in res.out
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    cols = rrd_columns(rrd)
    for feature in ("efficiency", "cup"):
        for learner in ("recorded", "map", "qmdp", "true"):
            assert (f"/plots/theta/{feature}/{learner}", "Scalars:scalars") in cols
    _assert_one_session_axis(rrd, _mcap(dataset), ("/tf", "/plots/theta/cup/qmdp"))
    thetas = pq.read_table(evaluation / THETAS_FILE)
    mine = thetas.filter(
        pc.and_(pc.equal(thetas["session_id"], SESSION), pc.equal(thetas["learner"], "qmdp"))
    )
    expected_t = np.round(mine["t_s"].to_numpy() * 1e9).astype(np.int64)
    expected_cup = [row[1] for row in mine["theta"].to_pylist()]
    t, values = series(recording_chunks(rrd), "/plots/theta/cup/qmdp", "Scalars:scalars", TIMELINE)
    np.testing.assert_array_equal(t, expected_t)
    np.testing.assert_allclose([v[0] for v in values], expected_cup)


def test_truncated_mcap_is_recovered(
    dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _mcap(dataset).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    rrd = tmp_path / "cut.rrd"
    res = run_cli(capsys, "view", str(cut), "--save", str(rrd))
    assert res.code == 0, res.err
    report = recover_mcap(cut, tmp_path / "expected.mcap")
    assert not report.source_complete and report.chunks_recovered > 0
    said = f"recovered {report.messages} messages in {report.chunks_recovered} complete chunks"
    assert said in res.out
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    rows = rrd_rows(rrd)
    scan = scan_mcap(tmp_path / "expected.mcap")
    # Rerun's importer saw every recovered message (a bare convert would give an empty .rrd)
    assert rows[("/tf", "Transform3D:quaternion")] >= len(scan.messages["/tf"]) > 0
    assert rows[("/world/human/force", "Arrows3D:vectors")] == len(scan.messages["/human/wrench"])
    assert cut.read_bytes() == data[: int(len(data) * 0.6)]


@pytest.mark.parametrize(
    "case", ["not-mcap", "empty", "no-session", "unknown-session", "not-dataset"]
)
def test_bad_input_is_one_line_and_exit_2(
    case: str, dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if case == "not-mcap":
        bad = tmp_path / "notes.mcap"
        bad.write_text("hello\n")
        args = [str(bad)]
    elif case == "empty":
        bad = tmp_path / "empty.mcap"
        bad.write_bytes(b"")
        args = [str(bad)]
    elif case == "no-session":
        args = [str(dataset), "--session", "nope"]
    elif case == "unknown-session":
        args = [str(_mcap(dataset)), "--session", SESSION]
    else:
        (tmp_path / "folder").mkdir()
        args = [str(tmp_path / "folder")]
    rrd = tmp_path / "x.rrd"
    res = run_cli(capsys, "view", *args, "--save", str(rrd))
    assert res.code == 2
    assert res.err.startswith("phri: error: ") and res.err.count("\n") == 1, res.err
    assert "Traceback" not in res.err
    assert not rrd.exists()


def test_no_display_suggests_save(
    dataset: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    res = run_cli(capsys, "view", str(_mcap(dataset)))
    assert res.code == 2
    assert "no display" in res.err and "--save" in res.err


def test_native_view_streams_to_the_viewer_and_writes_nothing(
    dataset: Path, tmp_path: Path
) -> None:
    """Without --save/--serve the recording goes to the viewer listening on --grpc-port over
    gRPC (here a real ``rerun --save`` receiver stands in for the native viewer, so no display
    is needed): it gets every layer --save writes, and no file or folder is left behind."""
    port, _ = _free_ports()
    received, tmpdir = tmp_path / "received.rrd", tmp_path / "tmp"
    tmpdir.mkdir()
    env = {**os.environ, "RERUN_ANALYTICS": "0", "DISPLAY": ":phri-test", "TMPDIR": str(tmpdir)}
    exe = Path(sys.executable).with_name("rerun")
    receiver = subprocess.Popen(
        [str(exe), "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    try:
        _wait_accepting(port)
        mcap = _mcap(dataset)
        command = [sys.executable, "-m", "phri_data.cli.main", "view", str(mcap)]
        res = subprocess.run(
            [*command, "--grpc-port", str(port)],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
            check=False,
        )
        assert res.returncode == 0, res.stderr
        assert f"opened session {SESSION} in the Rerun viewer (127.0.0.1:{port})" in res.stdout
        assert list(tmpdir.iterdir()) == []  # no temporary .rrd, no private folder
        saved = tmp_path / "saved.rrd"
        assert main(["view", str(mcap), "--save", str(saved)]) == 0
        expected = {(e, c) for e, c in rrd_columns(saved) if not e.startswith(("/view", "/con"))}
        deadline = time.monotonic() + 60
        while not expected <= _columns_so_far(received):  # the receiver writes as it gets
            assert time.monotonic() < deadline, sorted(expected - _columns_so_far(received))
            time.sleep(0.5)
    finally:
        os.killpg(receiver.pid, 2)
        try:
            receiver.wait(timeout=30)
        except subprocess.TimeoutExpired:  # never leave the receiver behind
            os.killpg(receiver.pid, 9)
            receiver.wait(timeout=30)


def test_view_imports_no_simulator_and_no_kinematics(dataset: Path, tmp_path: Path) -> None:
    """`phri view --save` pays only for what it shows: no MuJoCo, no learner, no pandas
    (which pyarrow would import for nothing), and the task scene's pinocchio and scipy only
    in its helper process (`phri_data.viz.helper`). ``main()`` reads ``sys.argv`` as the
    console script does."""
    heavy = ("mujoco", "scipy", "pinocchio", "crocoddyl", "filterpy", "duckdb", "pandas")
    probe = (
        "import contextlib, io, json, sys, warnings\n"
        "from phri_data.cli.main import main\n"
        "from rerun.error_utils import RerunWarning\n"
        "warnings.simplefilter('error', RerunWarning)  # rerun-sdk warns when it drops a batch\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    code = main()\n"
        f"loaded = sorted(m for m in {heavy!r} if sys.modules.get(m) is not None)\n"
        "print(json.dumps([code, loaded]))\n"
    )
    rrd = tmp_path / "lean.rrd"
    res = subprocess.run(
        [sys.executable, "-c", probe, "view", str(_mcap(dataset)), "--save", str(rrd)],
        capture_output=True,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
        timeout=300,
        check=True,
    )
    assert json.loads(res.stdout.strip().splitlines()[-1]) == [0, []]
    assert ("/world/scene/goal", "Arrows3D:vectors") in rrd_columns(rrd)  # the helper's scene


def _wait_accepting(port: int) -> None:
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            assert time.monotonic() < deadline, f"nothing listens on {port}"
            time.sleep(0.2)


def _columns_so_far(rrd: Path) -> set[tuple[str, str]]:
    """`rrd_columns` of a file a receiver is still writing (empty while it cannot be read)."""
    try:
        return rrd_columns(rrd) if rrd.is_file() else set()
    except AssertionError:
        return set()


def _free_ports() -> tuple[int, int]:
    """Two distinct free ports (both held while asking, so they cannot be the same)."""
    with socket.socket() as a, socket.socket() as b:
        a.bind(("127.0.0.1", 0))
        b.bind(("127.0.0.1", 0))
        return int(a.getsockname()[1]), int(b.getsockname()[1])


def test_serve_binds_localhost_and_prints_url(dataset: Path) -> None:
    web, grpc = _free_ports()
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "phri_data.cli.main",
            "view",
            str(_mcap(dataset)),
            "--serve",
            "--web-port",
            str(web),
            "--grpc-port",
            str(grpc),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        url = ""
        assert proc.stdout is not None
        for line in proc.stdout:
            if "serving the web viewer at" in line:
                url = line.split(" at ", 1)[1].strip()
                break
        assert url.startswith(f"http://127.0.0.1:{web}/")
        deadline = time.monotonic() + 30
        while True:
            try:
                socket.create_connection(("127.0.0.1", web), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "web viewer never listened"
                time.sleep(0.2)
        for port in (web, grpc):
            listening = subprocess.run(
                ["ss", "-ltnH", f"sport = :{port}"], capture_output=True, text=True, check=False
            )
            local = {line.split()[3] for line in listening.stdout.splitlines() if line.strip()}
            if listening.returncode == 0 and local:  # `ss` is there: check every listener
                assert local == {f"127.0.0.1:{port}"}, local
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)


def test_imported_study_session_views(
    shared_datasets: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A real CoRL 2017 session (imported) animates the twin on the session-time axis, shows
    the study's human joint torques as ‖τ_H‖ per joint and in total (it logged no wrench) and
    the weight the study robot learned."""
    ds = tmp_path / "corl"
    sid = "corl2017-p00-table-B1"
    res = run_cli(
        capsys,
        "import",
        "iact-corl2017",
        str(shared_datasets / "iact_corl2017"),
        "--out",
        str(ds),
        "--only",
        sid,
        "--quiet",
    )
    assert res.code == 0, res.err
    rrd = tmp_path / "corl.rrd"
    res = run_cli(capsys, "view", str(ds), "--save", str(rrd))  # one session: no --session
    assert res.code == 0, res.err
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    rows = rrd_rows(rrd)
    assert rows[("/tf", "Transform3D:quaternion")] > 0
    assert rows[("/plots/theta/table/recorded", "Scalars:scalars")] >= 2
    assert ("/world/scene/table", "Boxes3D:half_sizes") in rows
    # no wrench logged: no zero arrows or zero ‖F_H‖, the torque panel instead
    assert not {e for e, _ in rows} & {"/world/human/force", "/plots/force/magnitude"}
    mcap = ds / "sessions" / f"{sid}.mcap"
    torque = tuple(joint_torque_entity(p) for p in ("total", "joint_1", "joint_7"))
    _assert_one_session_axis(rrd, mcap, ARM + torque + ("/plots/theta/table/recorded",))
    assert FORCE_PANEL_NAMES["joint_torque"] in blueprint_values(rrd, "ViewBlueprint:display_name")
    steps = pq.read_table(ds / "tables" / "steps" / f"{sid}.parquet")
    t_steps = steps["t_ns"].to_numpy()
    tau = np.asarray(steps["tau_human_Nm"].to_pylist(), dtype=np.float64)
    assert tau.shape == (len(t_steps), len(JOINT_NAMES)) and np.abs(tau).max() > 1.0
    chunks = recording_chunks(rrd)
    t, total = series(chunks, joint_torque_entity("total"), "Scalars:scalars", TIMELINE)
    np.testing.assert_array_equal(t, t_steps)
    np.testing.assert_allclose([v[0] for v in total], np.linalg.norm(tau, axis=1), rtol=1e-9)
    for j in range(len(JOINT_NAMES)):
        entity = joint_torque_entity(f"joint_{j + 1}")
        t, values = series(chunks, entity, "Scalars:scalars", TIMELINE)
        np.testing.assert_array_equal(t, t_steps)
        np.testing.assert_allclose([v[0] for v in values], np.abs(tau[:, j]), rtol=1e-9)
