"""docs/format.md documents exactly what the code writes: its version, every MCAP topic with its
type, and every column of every Parquet table, and nothing the code does not write."""

from __future__ import annotations

import re
from pathlib import Path

import pyarrow as pa
import pytest

from phri_data.schema.records import FORMAT_VERSION
from phri_data.schema.sessions import SESSIONS_SCHEMA
from phri_data.schema.topics import TOPICS
from phri_data.store.feedback_tables import COMPARISONS_SCHEMA, DEMONSTRATIONS_SCHEMA, ESTOPS_SCHEMA
from phri_data.store.tables import CORRECTIONS_SCHEMA, PLANS_SCHEMA, STEPS_SCHEMA

FORMAT_MD = Path(__file__).resolve().parents[1] / "docs" / "format.md"
_CODE = re.compile(r"`([^`]+)`")


def _section(text: str, heading: str) -> str:
    """The text under ``heading`` (a markdown heading line) up to the next heading."""
    lines = text.splitlines()
    start = lines.index(heading) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("#")), len(lines))
    return "\n".join(lines[start:end])


def _first_cells(section: str) -> list[str]:
    """The first cell of every body row of the section's tables."""
    rows = [line for line in section.splitlines() if line.startswith("|")]
    return [r.split("|")[1].strip() for r in rows if not set(r) <= set("|-: ")][1:]


def _table_rows(section: str) -> list[list[str]]:
    rows = [line for line in section.splitlines() if line.startswith("|")]
    body = [r for r in rows[1:] if not set(r) <= set("|-: ")]
    return [[cell.strip() for cell in r.split("|")[1:-1]] for r in body]


def _documented_columns(heading: str) -> list[str]:
    cells = _first_cells(_section(FORMAT_MD.read_text(encoding="utf-8"), heading))
    return [name for cell in cells for name in _CODE.findall(cell)]


def test_the_spec_is_the_version_the_code_writes() -> None:
    first = FORMAT_MD.read_text(encoding="utf-8").splitlines()[0]
    assert first == f"# Dataset format ({FORMAT_VERSION})"
    history = _table_rows(_section(FORMAT_MD.read_text(encoding="utf-8"), "## Compatibility"))
    assert history[-1][0] == FORMAT_VERSION, "the version table must end with this version"


def test_every_topic_is_documented_with_its_type_and_no_other() -> None:
    rows = _table_rows(_section(FORMAT_MD.read_text(encoding="utf-8"), "### Topics"))
    documented = {_CODE.findall(r[0])[0]: _CODE.findall(r[1])[0] for r in rows}
    assert documented == {t.name: t.schema_name for t in TOPICS}


@pytest.mark.parametrize(
    ("heading", "schema"),
    [
        ("### steps", STEPS_SCHEMA),
        ("### corrections", CORRECTIONS_SCHEMA),
        ("### plans", PLANS_SCHEMA),
        ("### sessions", SESSIONS_SCHEMA),
        ("### comparisons", COMPARISONS_SCHEMA),
        ("### demonstrations", DEMONSTRATIONS_SCHEMA),
        ("### estops", ESTOPS_SCHEMA),
    ],
)
def test_every_column_is_documented_once_and_no_other(heading: str, schema: pa.Schema) -> None:
    documented = _documented_columns(heading)
    assert len(documented) == len(set(documented)), f"{heading}: a column is listed twice"
    assert sorted(documented) == sorted(schema.names)
