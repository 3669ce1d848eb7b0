"""Options that several subcommands share, defined once."""

from __future__ import annotations

import argparse

__all__ = ["add_config_option"]


def add_config_option(parser: argparse.ArgumentParser, what: str = "config") -> None:
    """`--config CFG`: a YAML file or a shipped config by name (`default`, `paper`,
    `jetson`); `load_config` resolves it (None: the shipped `default.yaml`)."""
    parser.add_argument(
        "--config",
        default=None,
        metavar="CFG",
        help=f"{what}: a YAML file or a shipped name (default, paper, jetson); default: default",
    )
