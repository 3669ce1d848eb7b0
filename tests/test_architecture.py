"""The import rule of docs/architecture.md, checked on the source: a package imports only
from packages in lower layers (the data flow's upstream), never sideways or upwards;
`estimators` imports nothing of `cbgraph`; only the entry points compose everything.
Every import counts, also one inside a function (a deferred import is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# Lowest first. A package may import from any lower layer and from itself.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("estimators",),
    (
        "cbgraph",
        "cbgraph.errors",
        "cbgraph.camera",
        "cbgraph.clock",
        "cbgraph.paths",
        "cbgraph.metrics",
    ),
    ("cbgraph.io",),
    ("cbgraph.sources", "cbgraph.sinks", "cbgraph.plots"),
    ("cbgraph.frontend", "cbgraph.control"),
    ("cbgraph.sim",),
    ("cbgraph.sample",),
    ("cbgraph.pipeline",),
    ("cbgraph.online",),
    ("cbgraph.config",),
)
# Programs, not parts: they compose the config and everything below it.
ENTRY_POINTS = ("cbgraph.cli", "cbgraph.online.ros2_node")


def _package(module: str) -> str | None:
    """The unit of the rule a module belongs to: `estimators`, or `cbgraph.<first part>`."""
    parts = module.split(".")
    if parts[0] == "estimators":
        return "estimators"
    if parts[0] != "cbgraph":
        return None
    return ".".join(parts[:2])


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for root in ("cbgraph", "estimators"):
        for path in sorted((REPO / root).rglob("*.py")):
            name = ".".join(path.relative_to(REPO).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _layer(package: str) -> int:
    for i, members in enumerate(LAYERS):
        if package in members:
            return i
    raise AssertionError(f"{package} is in no layer of docs/architecture.md: place it there")


def violations(modules: dict[str, Path]) -> list[str]:
    """Every import of `modules` (name -> file) that breaks the rule, as text."""
    found: list[str] = []
    for module, path in modules.items():
        if module.startswith(ENTRY_POINTS):
            continue
        source = _package(module)
        assert source is not None
        for target_module in sorted(_imports(path)):
            target = _package(target_module)
            if target_module.startswith(ENTRY_POINTS):
                found.append(f"{module} imports the entry point {target_module}")
            elif target is not None and target != source and _layer(target) >= _layer(source):
                found.append(f"{module} imports {target_module} (layer {_layer(target)})")
    return found


def test_every_import_goes_down_the_layers() -> None:
    assert violations(_modules()) == []


def test_the_rule_finds_an_upward_and_a_sideways_import(tmp_path: Path) -> None:
    """The check itself, on files written here: the frame source importing the front end
    (upwards), the front end importing the controller (sideways), and a package importing
    the CLI are refused; importing downwards and within a package are not."""
    files = {
        "cbgraph.sources.bag": "from cbgraph.frontend.measurement import MeasurementBuilder\n",
        "cbgraph.frontend.runner": "def f():\n    import cbgraph.control.follow\n",
        "cbgraph.pipeline.offline": "from cbgraph.cli.main import main\nimport cbgraph.io\n",
        "cbgraph.sim.run": "from cbgraph.sim import config\nfrom estimators import base\n",
    }
    modules = {}
    for name, text in files.items():
        path = tmp_path / f"{name}.py"
        path.write_text(text, encoding="utf-8")
        modules[name] = path
    assert violations(modules) == [
        "cbgraph.sources.bag imports cbgraph.frontend.measurement (layer 4)",
        "cbgraph.frontend.runner imports cbgraph.control.follow (layer 4)",
        "cbgraph.pipeline.offline imports the entry point cbgraph.cli.main",
    ]


def test_every_package_has_a_layer() -> None:
    packages = {_package(m) for m in _modules() if not m.startswith(ENTRY_POINTS)}
    for package in packages:
        assert package is not None
        _layer(package)
