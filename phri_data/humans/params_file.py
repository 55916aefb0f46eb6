"""Human-parameter files: a fitted (or hand-written) parameter set for one human model.

``phri calibrate`` writes one; ``phri record --human-params FILE`` records with it, and the
``corl2017`` preset is one shipped with the package (`phri_data/humans/calibrated/`). JSON::

    {"format": "phri-data human parameters 1",
     "model": "rational",                       # a registered human (phri list humans)
     "params": {"max_force_N": 6.1, ...},       # HumanParams fields, numbers
     "calibration": {...}}                      # optional: how the values were obtained

Fields not in ``params`` keep the model's own values. Reading validates every value against its
`HumanParams` range; an error names the file, the field and the value.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from phri_data.errors import ConfigError, PhriDataError

FILE_FORMAT: Final = "phri-data human parameters 1"
TWINS_FORMAT: Final = "phri-data twins 1"
"""A ``twins.json``: ``{"format", "model", "twins": {participant: relative path of its file}}``
(``phri calibrate --per-participant``)."""


@dataclass(frozen=True)
class HumanParamsFile:
    """A parsed human-parameter file: model name, parameter values, calibration facts."""

    model: str
    params: dict[str, float]
    calibration: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> bytes:
        """The file's bytes (sorted keys, 2-space indent, trailing newline): deterministic."""
        doc = {
            "format": FILE_FORMAT,
            "model": self.model,
            "params": self.params,
            "calibration": self.calibration,
        }
        return (json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n").encode()


def read_human_params(path: str | os.PathLike[str]) -> HumanParamsFile:
    """Parse and validate a human-parameter file; ConfigError naming file, field and value."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"--human-params {p}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"--human-params {p}: cannot read: {err}") from None
    except json.JSONDecodeError as err:
        raise ConfigError(f"{p}: not JSON (line {err.lineno}: {err.msg})") from None
    return parse_human_params_doc(doc, str(p))


def parse_human_params_doc(doc: Any, where: str, *, check_model: bool = True) -> HumanParamsFile:
    """Validate a decoded file (see `read_human_params`); `where` names it in errors.

    ``check_model``: also build the model with the values (the registry must be filled; the
    shipped presets are read while it is being filled, and check their values themselves)."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: expected a JSON object, got {type(doc).__name__}")
    if doc.get("format") != FILE_FORMAT:
        raise ConfigError(
            f"{where}: field 'format' = {doc.get('format')!r}, expected {FILE_FORMAT!r}"
        )
    model = doc.get("model")
    if not isinstance(model, str) or not model:
        raise ConfigError(f"{where}: field 'model' = {model!r} is not a human model name")
    params = doc.get("params")
    if not isinstance(params, dict):
        raise ConfigError(f"{where}: field 'params' must be an object, got {params!r}")
    values: dict[str, float] = {}
    for key, value in params.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ConfigError(f"{where}: field 'params.{key}' = {value!r} is not a finite number")
        values[str(key)] = float(value)
    calibration = doc.get("calibration", {})
    if not isinstance(calibration, dict):
        raise ConfigError(f"{where}: field 'calibration' must be an object, got {calibration!r}")
    if not check_model:
        return HumanParamsFile(model=model, params=values, calibration=calibration)
    from phri_data.humans.registry import HUMANS

    try:
        HUMANS.get(model)(**values)
    except PhriDataError as err:
        raise ConfigError(f"{where}: {err}") from None
    return HumanParamsFile(model=model, params=values, calibration=calibration)


def read_twins(path: str | Path) -> dict[str, HumanParamsFile]:
    """The twins of a ``twins.json`` by participant; ConfigError naming the file and field."""
    index = Path(path)
    try:
        doc = json.loads(index.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"--twins {index}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"--twins {index}: not a readable JSON file: {err}") from None
    if not isinstance(doc, dict) or doc.get("format") != TWINS_FORMAT:
        raise ConfigError(f"{index}: field 'format' is not {TWINS_FORMAT!r}")
    entries = doc.get("twins")
    if not isinstance(entries, dict) or not entries:
        raise ConfigError(f"{index}: field 'twins' must be a non-empty object")
    out = {}
    for person, rel in entries.items():
        if not isinstance(rel, str) or Path(rel).is_absolute() or ".." in Path(rel).parts:
            raise ConfigError(f"{index}: field 'twins.{person}' = {rel!r} is not a relative path")
        out[str(person)] = read_human_params(index.parent / rel)
    return out
