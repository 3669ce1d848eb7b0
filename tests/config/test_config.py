"""Config loading: frozen dataclasses from YAML, every error naming the file and the key."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from cbgraph.config import Config, ConfigError, load_config, with_estimator
from cbgraph.config.loader import build
from cbgraph.paths import CONFIG_DIR
from estimators.config import EstimatorConfig, GateConfig


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", ["default", "paper"])
def test_shipped_configs_load(name: str) -> None:
    config = load_config(CONFIG_DIR / f"{name}.yaml")
    assert isinstance(config, Config)
    assert config.source_file.endswith(f"{name}.yaml")


def test_paper_config_is_the_paper() -> None:
    est = load_config(CONFIG_DIR / "paper.yaml").estimator
    assert est.kind == "ekf"
    assert est.gate == GateConfig(kind="paper", paper_factor=1.25, paper_window=10)
    assert (est.ekf.q_p_m2, est.ekf.q_v_m2ps2) == (0.02, 0.8)
    assert est.depth_noise.kind == "paper" and est.depth_noise.paper_variance_m2 == 0.018


def test_missing_keys_take_defaults(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, "estimator:\n  kind: ekf\n"))
    assert config.estimator == dataclasses.replace(EstimatorConfig(), kind="ekf")


def test_config_is_frozen() -> None:
    config = load_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.estimator = EstimatorConfig()  # type: ignore[misc]


def test_unknown_key_names_file_and_key(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  gate:\n    knd: chi2\n")
    with pytest.raises(ConfigError, match=r"cfg\.yaml: unknown key 'estimator\.gate\.knd'; known keys: kind,"):
        load_config(path)


def test_wrong_type_names_file_and_key(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  smoother:\n    lag_s: one second\n")
    with pytest.raises(ConfigError, match=r"cfg\.yaml: estimator\.smoother\.lag_s: expected a number, got 'one second'"):
        load_config(path)


def test_bad_literal_lists_choices(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  gate:\n    kind: sometimes\n")
    with pytest.raises(
        ConfigError, match=r"estimator\.gate\.kind: 'sometimes' is not one of 'paper', 'chi2', 'none'"
    ):
        load_config(path)


def test_bool_is_not_a_number(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  gate:\n    chi2_threshold: true\n")
    with pytest.raises(ConfigError, match=r"estimator\.gate\.chi2_threshold: expected a number, got True"):
        load_config(path)


def test_unknown_estimator_kind_lists_known(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  kind: particle\n")
    with pytest.raises(
        ConfigError,
        match=r"cfg\.yaml: estimator\.kind: unknown estimator kind 'particle'; known kinds: ekf, smoother",
    ):
        load_config(path)


def test_invalid_value_names_section(tmp_path: Path) -> None:
    path = write(tmp_path, "estimator:\n  smoother:\n    lag_s: -1\n")
    with pytest.raises(ConfigError, match=r"cfg\.yaml: estimator: smoother\.lag_s must be a positive number, got -1\.0"):
        load_config(path)


def test_not_yaml_and_not_mapping(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"cfg\.yaml: not valid YAML"):
        load_config(write(tmp_path, "estimator: [unclosed\n"))
    with pytest.raises(ConfigError, match=r"cfg\.yaml: the top level must be a mapping, got list"):
        load_config(write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ConfigError, match=r"cfg\.yaml: estimator: expected a mapping, got str"):
        load_config(write(tmp_path, "estimator: ekf\n"))


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match=r"nope\.yaml: cannot read config: No such file or directory"):
        load_config("nope.yaml")


def test_with_estimator_overrides_and_validates() -> None:
    config = load_config(CONFIG_DIR / "paper.yaml")
    assert with_estimator(config, "smoother").estimator.kind == "smoother"
    assert with_estimator(config, None) is config
    with pytest.raises(ConfigError, match=r"--estimator: unknown estimator kind 'kf'; known kinds: ekf, smoother"):
        with_estimator(config, "kf")


def test_build_tuple_and_optional() -> None:
    @dataclasses.dataclass(frozen=True)
    class Section:
        band: tuple[float, float] = (0.0, 1.0)
        name: str | None = None
        path: Path | None = None

    built = build(Section, {"band": [3, 10], "name": None, "path": "~/x.pt"}, source="f.yaml", key="s")
    assert built.band == (3.0, 10.0) and built.name is None
    assert built.path == Path("~/x.pt").expanduser()
    with pytest.raises(ConfigError, match=r"f\.yaml: s\.band: expected 2 items, got 3"):
        build(Section, {"band": [1, 2, 3]}, source="f.yaml", key="s")


def test_reference_is_current() -> None:
    """docs/config.md is generated from the dataclasses; regenerate it when a key changes:
    `python -m cbgraph.config.reference > docs/config.md`."""
    from cbgraph.config.reference import reference_markdown
    from cbgraph.paths import REPO_ROOT

    committed = (REPO_ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert committed == reference_markdown(), "docs/config.md is stale: regenerate it"


def test_reference_lists_every_key_of_the_shipped_configs() -> None:
    from cbgraph.config.loader import read_yaml
    from cbgraph.config.reference import reference_markdown

    text = reference_markdown()

    def keys(data: dict, prefix: str = "") -> list[str]:
        out = []
        for k, v in data.items():
            key = f"{prefix}.{k}" if prefix else k
            out += keys(v, key) if isinstance(v, dict) else [key]
        return out

    for name in ("default", "paper", "jetson"):
        for key in keys(read_yaml(CONFIG_DIR / f"{name}.yaml")):
            assert f"`{key}`" in text, f"{name}.yaml key {key} missing from the reference"
