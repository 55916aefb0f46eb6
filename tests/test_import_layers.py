"""Every import in `phri_data` runs down the layers (README "Layout"): a module imports only
modules of its own layer or of the layers below it, and no two modules import each other.

Drawn from the source with `ast`, so a lazy import inside a function counts like any other."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "phri_data"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "faults", "registry", "provenance"),
    ("schema",),
    ("robot",),
    ("tasks",),
    ("planning",),
    ("humans",),
    ("learners",),
    ("plugins",),
    ("testing",),
    ("store",),
    ("executors", "ray_nodes"),
    ("metrics",),
    ("recorders",),
    ("datasets",),
    ("evaluators",),
    ("importers",),
    ("calibration",),
    ("viz",),
    ("api",),
    ("cli",),
)
"""Bottom to top. The package's own ``__init__`` (its version, `PhriDataError`) is in the first."""

RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The phri_data modules `path` imports: ``from pkg import mod`` names ``pkg.mod`` (not
    ``pkg``), ``from mod import name`` names ``mod``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.add(sub if sub in modules else node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m in modules}


def _graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: _imports(path, set(paths)) - {name} for name, path in paths.items()}


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:  # the package itself: its version and base error
        return 0
    top = parts[1]
    if top not in RANK:
        raise AssertionError(
            f"{module}: package {top!r} is in no layer of tests/test_import_layers.py"
        )
    return RANK[top]


def test_every_package_has_a_layer() -> None:
    for path in PACKAGE.iterdir():
        if path.name.startswith(("_", ".")) or path.name in ("py.typed", "__pycache__"):
            continue
        assert path.stem in RANK, f"phri_data/{path.name} is in no layer"


def test_imports_run_down_the_layers() -> None:
    upward = [
        f"{a} -> {b}"
        for a, targets in sorted(_graph().items())
        for b in sorted(targets)
        if _layer(b) > _layer(a)
    ]
    assert not upward, "imports against the layer order:\n" + "\n".join(upward)


def test_no_two_modules_import_each_other() -> None:
    graph = _graph()
    circles = sorted(
        f"{a} <-> {b}" for a, targets in graph.items() for b in targets if a < b and a in graph[b]
    )
    assert not circles, "import circles:\n" + "\n".join(circles)


@pytest.mark.parametrize(
    ("module", "imports", "bad"),
    [
        ("phri_data.recorders.x", "phri_data.evaluators.replay", True),
        ("phri_data.evaluators.x", "phri_data.recorders.session", False),
        ("phri_data.store.x", "phri_data.datasets.reader", True),
        ("phri_data.importers.x", "phri_data.evaluators.replay", False),
    ],
)
def test_the_check_tells_up_from_down(module: str, imports: str, bad: bool) -> None:
    assert (_layer(imports) > _layer(module)) is bad
