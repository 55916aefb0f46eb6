"""Session protocol specs: parsing and checking the short strings that name a protocol
(``corrections+comparisons:3``; what each part means: `phri_data.recorders.protocol`).

Kept apart from the running protocol, which needs the session setup that needs this.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from phri_data.errors import ConfigError

if TYPE_CHECKING:
    from phri_data.tasks.base import Task

DEFAULT_PROTOCOL: Final = "corrections"
MAX_QUERIES: Final = 100
"""Most comparison queries one session asks."""
ESTOP_MODES: Final = ("keep-out", "boltzmann")
"""The e-stop parts' modes; each is the `EStopRecord.reason` of its stops (the names of
`phri_data.schema.feedback.ESTOP_REASONS`, spelled here so that parsing imports no numpy)."""
SPEC_HELP: Final = (
    "parts joined by '+': corrections, comparisons:N, estop[:keep-out|boltzmann], demonstration[:S]"
)


@dataclass(frozen=True)
class ProtocolSpec:
    """A parsed protocol: corrections on/off, the number of comparison queries after the task,
    the e-stop mode ("": none, else an `ESTOP_MODES` name) and the length (s) of the
    demonstrated segment from t = 0 (0: none; inf: the whole task)."""

    corrections: bool = True
    comparisons: int = 0
    estop: str = ""
    demonstration_s: float = 0.0

    @property
    def name(self) -> str:
        """The canonical spec (parts in the order of the module docstring)."""
        parts = ["corrections"] if self.corrections else []
        if self.comparisons:
            parts.append(f"comparisons:{self.comparisons}")
        if self.estop:
            parts.append("estop" if self.estop == "keep-out" else f"estop:{self.estop}")
        if self.demonstration_s == math.inf:
            parts.append("demonstration")
        elif self.demonstration_s:
            parts.append(f"demonstration:{self.demonstration_s:g}")
        return "+".join(parts)

    @property
    def is_default(self) -> bool:
        """Whether this is today's behaviour (corrections only)."""
        return self == ProtocolSpec()


def parse_protocol(text: str, flag: str = "--protocol") -> ProtocolSpec:
    """The `ProtocolSpec` of a spec such as ``corrections+comparisons:3``; a bad spec raises
    `ConfigError` naming ``flag`` and the value."""
    values: dict[str, object] = {"corrections": False}
    seen: set[str] = set()
    for part in text.strip().split("+"):
        name, sep, arg = part.strip().partition(":")
        if name in seen:
            raise ConfigError(f"{flag} {text!r}: {name!r} appears twice")
        seen.add(name)
        if name == "corrections" and not sep:
            values["corrections"] = True
        elif name == "comparisons":
            values["comparisons"] = _count(text, flag, name, arg if sep else "1")
        elif name == "estop" and (not sep or arg in ESTOP_MODES):
            values["estop"] = arg if sep else "keep-out"
        elif name == "demonstration":
            values["demonstration_s"] = _seconds(text, flag, arg) if sep else math.inf
        else:
            raise ConfigError(f"{flag} {text!r}: unknown part {part.strip()!r}; {SPEC_HELP}")
    return ProtocolSpec(**values)  # type: ignore[arg-type]


def _count(text: str, flag: str, name: str, arg: str) -> int:
    try:
        n = int(arg)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_QUERIES:
        raise ConfigError(
            f"{flag} {text!r}: {name} takes a count 1 to {MAX_QUERIES}, e.g. {name}:3, got {arg!r}"
        )
    return n


def _seconds(text: str, flag: str, arg: str) -> float:
    try:
        value = float(arg)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(
            f"{flag} {text!r}: demonstration takes a segment length in seconds > 0, e.g. "
            f"demonstration:5, got {arg!r}"
        )
    return value


def check_protocol_task(spec: ProtocolSpec, task: Task, duration_s: float | None) -> None:
    """Raise `ConfigError` when the task cannot run the protocol in a session of duration_s
    (None: the task's own): feedback needs an objective task, a keep-out e-stop a zone, and a
    demonstrated segment whole waypoint intervals within the session."""
    if spec.is_default:
        return
    name = spec.name
    if task.kind != "objective":
        raise ConfigError(
            f"--protocol {name!r}: needs an objective task (the study tasks); task "
            f"{task.name!r} is {task.kind}"
        )
    from phri_data.tasks.zones import keepout_zone  # here: parsing a spec needs no kinematics

    if spec.estop == "keep-out" and keepout_zone(task.name) is None:
        raise ConfigError(f"--protocol {name!r}: task {task.name!r} has no keep-out zone")
    if spec.demonstration_s and spec.demonstration_s != math.inf:
        session_s = task.duration_s if duration_s is None else duration_s
        intervals = spec.demonstration_s / task.waypoint_dt_s
        if abs(intervals - round(intervals)) > 1e-9 or spec.demonstration_s > min(
            session_s, task.duration_s
        ):
            raise ConfigError(
                f"--protocol {name!r}: the demonstrated segment must be whole "
                f"{task.waypoint_dt_s:g} s waypoint intervals of task {task.name!r}, at most "
                f"{min(session_s, task.duration_s):g} s"
            )
