"""Build a registered learner from text settings (``--learner-param KEY=VALUE``, ``--combine``)."""

from __future__ import annotations

import inspect

from phri_data.errors import ConfigError
from phri_data.learners import LEARNERS, Learner

_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def make_learner(name: str, params: dict[str, str]) -> Learner:
    """A registered learner built with text parameters (``--learner-param``): numbers are
    converted; an unknown parameter is a one-line ConfigError naming the learner."""
    kwargs: dict[str, object] = {}
    for key, text in params.items():
        try:
            kwargs[key] = int(text)
        except ValueError:
            try:
                kwargs[key] = float(text)
            except ValueError:
                kwargs[key] = text
    factory = LEARNERS.get(name)
    valid = _declared_settings(name)
    unknown = sorted(set(kwargs) - set(valid)) if valid is not None else []
    if unknown:
        raise ConfigError(
            f"learner {name!r} does not take {unknown}; valid: {', '.join(valid or ()) or '(none)'}"
        )
    try:
        return factory(**kwargs)
    except TypeError as err:
        raise ConfigError(f"learner {name!r} does not take {sorted(kwargs)}: {err}") from err


def learner_settings(name: str) -> tuple[str, ...]:
    """The KEYs ``--learner-param KEY=VALUE`` accepts for learner `name`, sorted.

    The keyword parameters of the factory's ``__init__`` and of each base class it forwards
    ``**kwargs`` to, plus the names in its ``extra_settings`` attribute (settings it reads from
    ``**kwargs`` itself, e.g. gp-q's). Empty when they cannot be known (a plug-in that takes
    ``**kwargs`` without declaring them).
    """
    return _declared_settings(name) or ()


def _declared_settings(name: str) -> tuple[str, ...] | None:
    """`learner_settings`, or None when the list may be incomplete."""
    factory = LEARNERS.get(name)
    extra = getattr(factory, "extra_settings", None)
    keys = set(extra or ())
    if isinstance(factory, type):
        inits = [c.__dict__["__init__"] for c in factory.__mro__[:-1] if "__init__" in c.__dict__]
    else:
        inits = [factory]
    for init in inits:
        try:
            params = list(inspect.signature(init).parameters.values())
        except (TypeError, ValueError):
            return None
        keys.update(p.name for p in params if p.kind in _NAMED and p.name != "self")
        if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            return tuple(sorted(keys))
    return tuple(sorted(keys)) if extra is not None or not inits else None
