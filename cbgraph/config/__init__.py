"""The project's configuration: one YAML file, one frozen `Config`.

Each section is a frozen dataclass owned by the part it configures; `load_config` builds
them all, and every error names the file and the key.

Layering: every file builds on another. `extends: NAME` names it (a shipped config such as
`default` or `paper`, or a path relative to the file); without the key a file builds on
the shipped `default.yaml`, and `extends: null` builds on the code's own defaults (what
`default.yaml` itself does). Mappings merge key by key, the file's own value winning; a
list or a value replaces the one below it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from cbgraph.config.loader import ConfigError, build, read_yaml
from cbgraph.control.config import ControlConfig
from cbgraph.frontend.config import FrontendConfig
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.sim.config import SimConfig
from cbgraph.sources.config import SourceConfig
from estimators.config import EstimatorConfig
from estimators.registry import known_kinds

__all__ = ["EXTENDS_KEY", "Config", "ConfigError", "load_config", "with_estimator"]


@dataclass(frozen=True)
class Config:
    """The whole configuration. Sections not given in the file keep their defaults."""

    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    frontend: FrontendConfig = field(default_factory=FrontendConfig)
    source: SourceConfig = field(default_factory=SourceConfig)
    online: OnlineConfig = field(default_factory=OnlineConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    source_file: str = "<defaults>"


EXTENDS_KEY = "extends"
_DEFAULT_BASE = "default"


def load_config(path: Path | str | None = None) -> Config:
    """Load `path`: a YAML file, or a shipped config by name (`paper`); default: the shipped
    `default.yaml`. The file's layers (`extends`, see the module docstring) are merged first.
    """
    from cbgraph.paths import config_path

    file = config_path(path if path is not None else _DEFAULT_BASE)
    data = _layers(file, ())
    data.pop("source_file", None)
    config = build(Config, data, source=str(file))
    config = replace(config, source_file=str(file))
    if config.estimator.kind not in known_kinds():
        raise ConfigError(
            f"{file}: estimator.kind: unknown estimator kind {config.estimator.kind!r}; "
            f"known kinds: {', '.join(known_kinds())}"
        )
    return config


def _layers(file: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    """The mapping of `file` merged over the mapping of the file it extends, recursively."""
    from cbgraph.paths import CONFIG_DIR, config_path

    if not file.is_file():
        from cbgraph.paths import shipped_configs

        raise ConfigError(
            f"{file}: no such config file (shipped configs: {', '.join(shipped_configs())})"
        )
    data = read_yaml(file)
    is_base = file.resolve() == (CONFIG_DIR / f"{_DEFAULT_BASE}.yaml").resolve()
    parent = data.pop(EXTENDS_KEY, None if is_base else _DEFAULT_BASE)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise ConfigError(
            f"{file}: {EXTENDS_KEY}: expected a shipped config name or a path, got {parent!r}"
        )
    parent_file = config_path(parent, relative_to=file.parent)
    resolved = parent_file.resolve()
    if resolved == file.resolve() or resolved in (p.resolve() for p in chain):
        raise ConfigError(f"{file}: {EXTENDS_KEY}: {parent!r} extends this file again (a cycle)")
    if not parent_file.is_file():
        raise ConfigError(f"{file}: {EXTENDS_KEY}: no such config {parent!r}")
    return _merge(_layers(parent_file, (*chain, file)), data)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """`over` merged into `base`: mappings key by key, anything else replaced."""
    out = dict(base)
    for key, value in over.items():
        below = out.get(key)
        if isinstance(below, dict) and (value is None or isinstance(value, dict)):
            out[key] = _merge(below, value or {})  # an empty section changes nothing
        else:
            out[key] = value
    return out


def with_estimator(config: Config, kind: str | None) -> Config:
    """`config` with `estimator.kind` replaced (the commands' `--estimator` option)."""
    if kind is None:
        return config
    if kind not in known_kinds():
        raise ConfigError(
            f"--estimator: unknown estimator kind {kind!r}; known kinds: {', '.join(known_kinds())}"
        )
    return replace(config, estimator=replace(config.estimator, kind=kind))
