"""The info panel's human-model section (one helper for a session and a campaign)."""

from __future__ import annotations

from phri_data.viz.recording import human_params_lines


def test_human_parameters_become_a_sorted_table() -> None:
    lines = human_params_lines("corl2017", '{"stiffness_N_m": 30.03812, "beta": 2, "model": "x"}')
    assert lines[1] == "## Human model `corl2017`"
    assert lines[-3:] == ["| beta | `2` |", "| model | `x` |", "| stiffness_N_m | 30.04 |"]


def test_no_section_without_parameters() -> None:
    for text in ("", "{}", "not json", "[1, 2]"):
        assert human_params_lines("rational", text) == []
