"""A `SessionMcapWriter` of the JACO2 twin, for tests that write session files by hand."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from phri_data.recorders.mcap_writer import SessionMcapWriter
from phri_data.robot.description import JOINT_NAMES
from phri_data.robot.kinematics import ArmKinematics


def twin_writer(
    path: Path,
    kin: ArmKinematics,
    metadata: dict[str, Any] | None = None,
    config_json: bytes = b"{}",
) -> SessionMcapWriter:
    """A writer to `path` with the twin's URDF, joint names and origins and its kinematics
    (for /tf and the EE pose); `metadata` and `config_json` as `SessionMcapWriter` takes them."""
    return SessionMcapWriter(
        path,
        urdf=kin.urdf,
        joint_names=JOINT_NAMES,
        joint_origins=kin.joint_origins,
        metadata={} if metadata is None else metadata,
        config_json=config_json,
        kinematics=kin,
    )
