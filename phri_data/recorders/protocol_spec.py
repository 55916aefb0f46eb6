"""Session protocol specs: parsing and checking the short strings that name a protocol
(``corrections+comparisons:3``; what each part means: `phri_data.recorders.protocol`).

Kept apart from the running protocol, which needs the session setup that needs this.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from phri_data.errors import ConfigError

DEFAULT_PROTOCOL: Final = "corrections"
MAX_QUERIES: Final = 100
"""Most comparison queries (or demonstrations) one session asks."""
ESTOP_MODES: Final = ("keep-out", "boltzmann")
SPEC_HELP: Final = "parts joined by '+': corrections, comparisons:N, estop[:keep-out|boltzmann]"


@dataclass(frozen=True)
class ProtocolSpec:
    """A parsed protocol: corrections on/off, the number of comparison queries after the task,
    the e-stop mode ("": none, else an `ESTOP_MODES` name) and the number of demonstrations."""

    corrections: bool = True
    comparisons: int = 0
    estop: str = ""
    demonstrations: int = 0

    @property
    def name(self) -> str:
        """The canonical spec (parts in the order of the module docstring)."""
        parts = ["corrections"] if self.corrections else []
        if self.comparisons:
            parts.append(f"comparisons:{self.comparisons}")
        if self.estop:
            parts.append("estop" if self.estop == "keep-out" else f"estop:{self.estop}")
        if self.demonstrations:
            parts.append(
                "demonstration"
                if self.demonstrations == 1
                else f"demonstration:{self.demonstrations}"
            )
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


def check_protocol_task(spec: ProtocolSpec, task_name: str, task_kind: str) -> None:
    """Raise `ConfigError` when the task cannot run the protocol (module docstring)."""
    if spec.is_default:
        return
    if task_kind != "objective":
        raise ConfigError(
            f"--protocol {spec.name!r}: needs an objective task (the study tasks); task "
            f"{task_name!r} is {task_kind}"
        )
    from phri_data.tasks.zones import keepout_zone  # here: parsing a spec needs no kinematics

    if spec.estop == "keep-out" and keepout_zone(task_name) is None:
        raise ConfigError(f"--protocol {spec.name!r}: task {task_name!r} has no keep-out zone")
