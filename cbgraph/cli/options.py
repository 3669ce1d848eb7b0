"""Options that several subcommands share, defined once."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

__all__ = ["add_config_option", "add_confirm_option", "with_confirm"]


def add_config_option(parser: argparse.ArgumentParser, what: str = "config") -> None:
    """`--config CFG`: a YAML file or a shipped config by name (`default`, `paper`,
    `jetson`); `load_config` resolves it (None: the shipped `default.yaml`)."""
    parser.add_argument(
        "--config",
        default=None,
        metavar="CFG",
        help=f"{what}: a YAML file or a shipped name (default, paper, jetson); default: default",
    )


def add_confirm_option(parser: argparse.ArgumentParser) -> None:
    """`--confirm operator|auto`: how a captured target identity is confirmed (default: the
    config's `frontend.identity.confirm`)."""
    parser.add_argument(
        "--confirm",
        choices=("operator", "auto"),
        default=None,
        help="a target captured without a reference image waits for the operator (operator) "
        "or is confirmed at once (auto, for recordings); default: frontend.identity.confirm",
    )


def with_confirm(config: Any, confirm: str | None) -> Any:
    """`config` with `frontend.identity.confirm` set to `confirm` (None: unchanged)."""
    if confirm is None:
        return config
    frontend = config.frontend
    identity = dataclasses.replace(frontend.identity, confirm=confirm)
    return dataclasses.replace(config, frontend=dataclasses.replace(frontend, identity=identity))
