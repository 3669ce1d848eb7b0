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
    # The baseline rule's choice (docs/paper-mapping.md): the keypoint is the prediction and
    # replaces a depth reading Algorithm 2 flags.
    assert (est.ekf.variant, est.ekf.on_gated_depth) == ("keypoint_replaces_prediction", "skip")
    assert est.gate == GateConfig(kind="paper", paper_factor=1.25, paper_window=10)
    assert (est.ekf.q_p_m2, est.ekf.q_v_m2ps2) == (0.02, 0.8)
    assert est.depth_noise.kind == "paper" and est.depth_noise.paper_variance_m2 == 0.018


def test_missing_keys_take_default_yaml_values(tmp_path: Path) -> None:
    """A partial file builds on default.yaml (it used to reset to the code's defaults, which
    turned off the guards default.yaml switches on)."""
    config = load_config(write(tmp_path, "estimator:\n  kind: ekf\n"))
    assert config.estimator == dataclasses.replace(load_config().estimator, kind="ekf")
    assert config.estimator.gate.recover and config.estimator.keypoint_check.enabled


def test_extends_null_builds_on_the_code_defaults(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, "extends: null\nestimator:\n  kind: ekf\n"))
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
    with pytest.raises(ConfigError, match=r"cfg\.yaml: estimator\.smoother\.lag_s: must be in \(0, 60\], got -1\.0"):
        load_config(path)


def test_not_yaml_and_not_mapping(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"cfg\.yaml: not valid YAML"):
        load_config(write(tmp_path, "estimator: [unclosed\n"))
    with pytest.raises(ConfigError, match=r"cfg\.yaml: the top level must be a mapping, got list"):
        load_config(write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ConfigError, match=r"cfg\.yaml: estimator: expected a mapping, got str"):
        load_config(write(tmp_path, "estimator: ekf\n"))


def test_missing_file() -> None:
    with pytest.raises(
        ConfigError, match=r"nope\.yaml: no such config file \(shipped configs: default, jetson, paper\)"
    ):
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
            if key == "extends":  # the layering key, documented at the top of the reference
                assert "`extends`" in text
                continue
            assert f"`{key}`" in text, f"{name}.yaml key {key} missing from the reference"


# --- ranges, YAML numbers and layering (hostile configs) ---------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # Accepted before: every reading gated, negative variances written, a 1000 s window.
        ("estimator:\n  gate:\n    chi2_threshold: .nan\n",
         r"estimator\.gate\.chi2_threshold: must be a number in \(0, 1e\+06\], got nan"),
        ("estimator:\n  ekf:\n    q_p_m2: -0.1\n",
         r"estimator\.ekf\.q_p_m2: must be in \[0, 10000\], got -0\.1"),
        ("estimator:\n  ekf:\n    initial_variance_m2: .nan\n",
         r"estimator\.ekf\.initial_variance_m2: must be a number in \(0, 1e\+06\], got nan"),
        ("estimator:\n  smoother:\n    lag_s: 1000\n",
         r"estimator\.smoother\.lag_s: must be in \(0, 60\], got 1000\.0"),
        # Crashed later, naming nothing.
        ("estimator:\n  depth_noise:\n    paper_variance_m2: 0\n",
         r"estimator\.depth_noise\.paper_variance_m2: must be in \(0, 100\], got 0\.0"),
        ("estimator:\n  depth_noise:\n    paper_variance_m2: -1\n",
         r"estimator\.depth_noise\.paper_variance_m2: must be in \(0, 100\], got -1\.0"),
        ("estimator:\n  depth_noise:\n    baseline_m: 0\n",
         r"estimator\.depth_noise\.baseline_m: must be in \(0, 10\], got 0\.0"),
        ("estimator:\n  keypoint_noise:\n    sigma_m: 0\n",
         r"estimator\.keypoint_noise\.sigma_m: must be in \(0, 100\], got 0\.0"),
        ("frontend:\n  pose:\n    conf: 1.5\n",
         r"frontend\.pose\.conf: must be in \[0, 1\], got 1\.5"),
        ("control:\n  min_distance_m: .inf\n",
         r"control\.min_distance_m: must be a finite number in \[0, 100\], got inf"),
        ("frontend:\n  monocular:\n    paper:\n      low: {a: .nan, b: 1, c: 2}\n",
         r"frontend\.monocular\.paper\.low\.a: must be a number in \(-inf, inf\), got nan"),
    ],
)  # fmt: skip
def test_a_number_outside_its_range_fails_at_load_naming_the_key(
    tmp_path: Path, text: str, message: str
) -> None:
    with pytest.raises(ConfigError, match=r"cfg\.yaml: " + message):
        load_config(write(tmp_path, text))


def test_every_numeric_key_has_a_range() -> None:
    """So that no number reaches the estimators unchecked; docs/config.md prints them."""
    import typing

    from estimators.bounds import bounds_of

    missing: list[str] = []

    def walk(cls: type, prefix: str) -> None:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            hint = hints[f.name]
            if dataclasses.is_dataclass(hint):
                walk(hint, f"{prefix}{f.name}.")  # type: ignore[arg-type]
            elif {int, float} & set(typing.get_args(hint) or (hint,)) and bounds_of(f) is None:
                missing.append(prefix + f.name)

    walk(Config, "")
    assert missing == []


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path: Path) -> None:
    """PyYAML (YAML 1.1) read `1e-12` as the string '1e-12'."""
    config = load_config(write(tmp_path, "estimator:\n  scale:\n    random_walk_sigma_per_sqrt_s: 1e-12\n"))
    assert config.estimator.scale.random_walk_sigma_per_sqrt_s == 1e-12
    config = load_config(write(tmp_path, "control:\n  setpoint_m: 5E0\n"))
    assert config.control.setpoint_m == 5.0


def test_shipped_configs_load_by_name() -> None:
    assert load_config("paper") == load_config(CONFIG_DIR / "paper.yaml")
    assert load_config("jetson.yaml").source_file.endswith("jetson.yaml")


def test_jetson_keeps_the_guards_of_default_yaml() -> None:
    """jetson.yaml used to reset every key it did not give to the code's defaults, which
    turned off the chi-square lock-out recovery and the keypoint cross-check."""
    jetson, default = load_config("jetson").estimator, load_config("default").estimator
    assert jetson.gate == default.gate and jetson.gate.recover
    assert jetson.keypoint_check == default.keypoint_check and jetson.keypoint_check.enabled
    assert jetson.depth_noise.fx_px == 427.0


def test_paper_yaml_names_what_it_extends_and_keeps_the_paper() -> None:
    from cbgraph.config.loader import read_yaml

    assert read_yaml(CONFIG_DIR / "paper.yaml")["extends"] == "default"
    est = load_config("paper").estimator
    assert not est.gate.recover and not est.keypoint_check.enabled
    assert est.ekf.variant == "keypoint_replaces_prediction"  # the baseline rule's choice


def test_extends_a_file_relative_to_the_extending_one(tmp_path: Path) -> None:
    (tmp_path / "base.yaml").write_text("control:\n  setpoint_m: 6.0\n", encoding="utf-8")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "top.yaml").write_text("extends: ../base.yaml\ncontrol:\n  kd: 0.5\n", encoding="utf-8")
    config = load_config(sub / "top.yaml")
    assert (config.control.setpoint_m, config.control.kd) == (6.0, 0.5)
    # base.yaml itself builds on default.yaml: its guards are on.
    assert config.estimator.keypoint_check.enabled


def test_an_extends_cycle_and_a_missing_parent_are_named(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n", encoding="utf-8")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"b\.yaml: extends: 'a\.yaml' extends this file again"):
        load_config(tmp_path / "a.yaml")
    (tmp_path / "c.yaml").write_text("extends: nowhere\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"c\.yaml: extends: no such config 'nowhere'"):
        load_config(tmp_path / "c.yaml")
