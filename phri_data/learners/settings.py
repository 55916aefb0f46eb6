"""Checks of a learner's numeric settings, shared by the learners that deform plans.

Each raises `LearnerError` naming the learner, the setting and the value, so the CLI prints
one line (exit status 2) for a bad ``--learner-param``.
"""

from __future__ import annotations

import numpy as np

from phri_data.errors import LearnerError


def is_number(value: object) -> bool:
    """A real number (int or float, not bool); NaN and inf still need a range check."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def check_int_range(learner: str, name: str, value: object, low: int, high: int) -> None:
    """Raise unless `value` is an int (not bool) with low <= value <= high."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise LearnerError(
            f"{learner}: {name} must be an integer in [{low}, {high}], got {value!r}"
        )
