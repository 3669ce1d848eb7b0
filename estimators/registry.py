"""The one mapping from estimator kind to class; `create` builds the configured one and
`capabilities` says what a kind offers, so that nothing outside `estimators/` tests a name.
Adding an estimator touches its own module and `REGISTRY`, nothing else."""

from __future__ import annotations

from collections.abc import MutableMapping
from typing import Protocol

from estimators.base import Capabilities, Estimator
from estimators.config import EstimatorConfig
from estimators.ekf import PaperEkf
from estimators.errors import UnknownEstimatorError
from estimators.smoother import FixedLagSmoother

__all__ = ["REGISTRY", "EstimatorClass", "capabilities", "create", "known_kinds"]


class EstimatorClass(Protocol):
    """An estimator class: its capabilities, and a constructor from the config."""

    @property
    def capabilities(self) -> Capabilities: ...

    def __call__(self, config: EstimatorConfig) -> Estimator: ...


REGISTRY: MutableMapping[str, EstimatorClass] = {
    "ekf": PaperEkf,
    "smoother": FixedLagSmoother,
}


def known_kinds() -> list[str]:
    return sorted(REGISTRY)


def _lookup(name: str) -> EstimatorClass:
    try:
        return REGISTRY[name]
    except KeyError:
        raise UnknownEstimatorError(
            f"unknown estimator kind {name!r}; known kinds: {', '.join(known_kinds())}"
        ) from None


def capabilities(kind: str) -> Capabilities:
    """What the estimator `kind` offers (`UnknownEstimatorError` for an unknown name)."""
    return _lookup(kind).capabilities


def create(config: EstimatorConfig, kind: str | None = None) -> Estimator:
    """The estimator `kind` names (default: `config.kind`), built from `config`."""
    return _lookup(config.kind if kind is None else kind)(config)
