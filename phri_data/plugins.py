"""One place that lists every plug-in family (for `phri list`)."""

from __future__ import annotations


def describe_plugins(kind: str) -> list[tuple[str, str]]:
    """(name, one-line summary) of every registered tasks / humans / learners / profiles entry
    (a plug-in's summary: the first line of its docstring)."""
    if kind == "tasks":
        from phri_data.tasks import TASKS

        out = []
        for n in TASKS.names():
            task = TASKS.get(n)
            out.append(
                (
                    n,
                    f"{task.kind}: features {', '.join(task.feature_names)}; "
                    f"θ* = {list(task.theta_star)}",
                )
            )
        return out
    if kind == "humans":
        from phri_data.humans import HUMANS
        from phri_data.humans.presets import HUMAN_SUMMARIES

        return [(n, HUMAN_SUMMARIES.get(n) or _doc_line(HUMANS.get(n))) for n in HUMANS.names()]
    if kind == "profiles":
        from phri_data.learners.profiles import PROFILES

        return [(n, PROFILES.get(n).summary) for n in PROFILES.names()]
    from phri_data.learners import LEARNER_SUMMARIES, LEARNERS

    return [(n, LEARNER_SUMMARIES.get(n) or _doc_line(LEARNERS.get(n))) for n in LEARNERS.names()]


def _doc_line(entry: object) -> str:
    """The first line of a plug-in's docstring: the summary of an entry-point plug-in."""
    doc = getattr(entry, "__doc__", None) or ""
    return doc.strip().split("\n", 1)[0]
