"""The one mapping from estimator kind to class; `create` builds the configured one."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from estimators.base import Estimator
from estimators.config import EstimatorConfig
from estimators.ekf import PaperEkf
from estimators.errors import UnknownEstimatorError
from estimators.smoother import FixedLagSmoother

__all__ = ["REGISTRY", "create", "known_kinds"]

REGISTRY: Mapping[str, Callable[[EstimatorConfig], Estimator]] = {
    "ekf": PaperEkf,
    "smoother": FixedLagSmoother,
}


def known_kinds() -> list[str]:
    return sorted(REGISTRY)


def create(config: EstimatorConfig, kind: str | None = None) -> Estimator:
    """The estimator `kind` names (default: `config.kind`), built from `config`."""
    name = config.kind if kind is None else kind
    try:
        factory = REGISTRY[name]
    except KeyError:
        raise UnknownEstimatorError(
            f"unknown estimator kind {name!r}; known kinds: {', '.join(known_kinds())}"
        ) from None
    return factory(config)
