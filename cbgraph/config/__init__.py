"""The project's configuration: one YAML file, one frozen `Config`.

Each section is a frozen dataclass owned by the part it configures; `load_config` builds
them all, and every error names the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from cbgraph.config.loader import ConfigError, build, read_yaml
from cbgraph.control.config import ControlConfig
from cbgraph.frontend.config import FrontendConfig
from cbgraph.online.config import OnlineConfig
from cbgraph.sim.config import SimConfig
from cbgraph.sources.config import SourceConfig
from estimators.config import EstimatorConfig
from estimators.registry import known_kinds

__all__ = ["Config", "ConfigError", "load_config", "with_estimator"]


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


def load_config(path: Path | str | None = None) -> Config:
    """Load `path` (default: the shipped `data/configs/default.yaml`)."""
    from cbgraph.paths import CONFIG_DIR

    file = Path(path) if path is not None else CONFIG_DIR / "default.yaml"
    data = read_yaml(file)
    data.pop("source_file", None)
    config = build(Config, data, source=str(file))
    config = replace(config, source_file=str(file))
    if config.estimator.kind not in known_kinds():
        raise ConfigError(
            f"{file}: estimator.kind: unknown estimator kind {config.estimator.kind!r}; "
            f"known kinds: {', '.join(known_kinds())}"
        )
    return config


def with_estimator(config: Config, kind: str | None) -> Config:
    """`config` with `estimator.kind` replaced (the commands' `--estimator` option)."""
    if kind is None:
        return config
    if kind not in known_kinds():
        raise ConfigError(
            f"--estimator: unknown estimator kind {kind!r}; known kinds: {', '.join(known_kinds())}"
        )
    return replace(config, estimator=replace(config.estimator, kind=kind))
