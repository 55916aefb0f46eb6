"""Importers of real study logs (one `StudyImporter` protocol, one registry `IMPORTERS`).

``IMPORTERS.get("iact-corl2017")()`` builds an importer; `import_study` turns a study folder into
an ordinary phri-data dataset (docs/format.md). Registered here, explicitly:

* ``iact-corl2017`` — Bajcsy et al., CoRL 2017 (`phri_data.importers.iact_corl2017`);
* ``iact-hri2018`` — Bajcsy et al., HRI 2018 (`phri_data.importers.iact_hri2018`).

Another study's format is one module with one class implementing `StudyImporter`
(`phri_data.importers.base`), registered below or through the entry-point group
``phri_data.importers``; parsing helpers are in `phri_data.importers.csvlog`, and the
conversion to records, tables and metrics (`phri_data.importers.session`) is shared.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

from phri_data.importers.base import (
    OPTIMAL_LEARNER,
    PARTICIPANT,
    REFERENCE,
    StudyImporter,
    StudySession,
)
from phri_data.importers.csvlog import StudyLogError
from phri_data.importers.iact_corl2017 import IactCorl2017
from phri_data.importers.iact_hri2018 import IactHri2018
from phri_data.registry import Registry

ImporterFactory = Callable[[], StudyImporter]

IMPORTERS: Final[Registry[ImporterFactory]] = Registry(
    "importer", entry_point_group="phri_data.importers"
)
IMPORTERS.register(IactCorl2017.name, IactCorl2017)
IMPORTERS.register(IactHri2018.name, IactHri2018)

__all__ = [
    "IMPORTERS",
    "OPTIMAL_LEARNER",
    "PARTICIPANT",
    "REFERENCE",
    "ImporterFactory",
    "StudyImporter",
    "StudyLogError",
    "StudySession",
]
