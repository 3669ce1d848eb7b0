"""Monocular C-B distance from the S-H pixel length.

Two models behind one protocol, chosen by `frontend.monocular.kind`:

- `paper`: the paper's eq. 1, C-B in cm = a ln(x - b) + c, one (a, b, c) below the split
  (200 px) and one above: -48.03 ln(x - 179.4) + 401 and -240.2 ln(x - 47.3) + 1457.
  Fitted for the authors' camera, image size and a 1.80 m man. Undefined for x <= 179.4 px
  (the log's argument) and non-positive beyond x = 47.3 + exp(1457 / 240.2) = 478.5 px.
- `pinhole`: d = fx * L / x, L the person's S-H length in metres (0.50 m for men,
  0.45 m for women; DESIGN.md), fx the colour camera's focal length in pixels. Transfers
  across cameras and resolutions.

`fit_pinhole` and `fit_paper` fit either model to (sh_px, distance_m) pairs (`cbgraph
calibrate`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from estimators.bounds import bounded, bounded_required

__all__ = [
    "LogBranch",
    "MonocularConfig",
    "MonocularEstimate",
    "MonocularModel",
    "PaperFit",
    "PaperModel",
    "PaperModelConfig",
    "PinholeFit",
    "PinholeModel",
    "PinholeModelConfig",
    "build_model",
    "estimates_for_all",
    "fit_paper",
    "fit_pinhole",
]


@dataclass(frozen=True)
class LogBranch:
    """One branch of eq. 1: distance_cm = a * ln(x - b) + c, x the S-H length in px."""

    a: float = bounded_required()
    b: float = bounded_required()
    c: float = bounded_required()

    def distance_cm(self, sh_px: float) -> float:
        return self.a * math.log(sh_px - self.b) + self.c

    def slope_cm_per_px(self, sh_px: float) -> float:
        return self.a / (sh_px - self.b)


@dataclass(frozen=True)
class PaperModelConfig:
    """The paper's eq. 1. `reference_fx_px`: the focal length (px) the coefficients were
    fitted at; when set, S-H lengths are rescaled by reference_fx / fx before eq. 1 so the
    model can run at another resolution; None uses the pixel lengths as they are (the paper).
    `relative_sigma` and `keypoint_px_sigma` set the sigma reported with each distance."""

    low: LogBranch = field(default_factory=lambda: LogBranch(-48.03, 179.4, 401.0))
    high: LogBranch = field(default_factory=lambda: LogBranch(-240.2, 47.3, 1457.0))
    split_px: float = bounded(200.0, gt=0, le=1e5)
    reference_fx_px: float | None = bounded(None, ge=1, le=1e5)
    relative_sigma: float = bounded(0.06, ge=0, le=10)
    keypoint_px_sigma: float = bounded(2.0, ge=0, le=1000)


@dataclass(frozen=True)
class PinholeModelConfig:
    """d = fx * sh_length_m / sh_px. `relative_sigma`: between-people spread of L (about 6%);
    `keypoint_px_sigma`: noise of the S-H pixel length."""

    sh_length_m: float = bounded(0.50, gt=0, le=3)
    relative_sigma: float = bounded(0.06, ge=0, le=10)
    keypoint_px_sigma: float = bounded(2.0, ge=0, le=1000)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sh_length_m) and self.sh_length_m > 0):
            raise ValueError(f"sh_length_m must be a positive number, got {self.sh_length_m}")


@dataclass(frozen=True)
class MonocularConfig:
    """The `frontend.monocular:` section. `sigma`: `model` reports each model's sigma in the
    Measurement; `none` leaves it to the estimator's keypoint noise model (the paper)."""

    kind: Literal["pinhole", "paper"] = "pinhole"
    sigma: Literal["model", "none"] = "model"
    pinhole: PinholeModelConfig = field(default_factory=PinholeModelConfig)
    paper: PaperModelConfig = field(default_factory=PaperModelConfig)


@dataclass(frozen=True, slots=True)
class MonocularEstimate:
    """A monocular distance, or why there is none (`distance_m` None, `reason` set)."""

    model: str
    sh_px: float
    distance_m: float | None
    sigma_m: float | None
    reason: str | None = None

    @property
    def ok(self) -> bool:
        return self.distance_m is not None


@runtime_checkable
class MonocularModel(Protocol):
    """Maps an S-H length (px) at focal length fx (px) to a C-B distance (m)."""

    name: str

    def estimate(self, sh_px: float, fx_px: float) -> MonocularEstimate:
        """The distance with its sigma, or an estimate carrying the reason it has none."""
        ...

    def distance_m(self, sh_px: float, fx_px: float) -> float:
        """The distance, metres; raises `OutOfModelRangeError` outside the model's domain."""
        ...


def _out_of_range(reason: str | None) -> Exception:
    # Imported here: `cbgraph.config` imports this module while `cbgraph.errors` may still
    # be initialising (it imports `cbgraph.config.loader`).
    from cbgraph.frontend.errors import OutOfModelRangeError

    return OutOfModelRangeError(str(reason))


def _bad_length(sh_px: float) -> str | None:
    if not (math.isfinite(sh_px) and sh_px > 0):
        return f"S-H length {sh_px} px is not a positive number"
    return None


class PinholeModel:
    """d = fx * L / sh_px."""

    name = "pinhole"

    def __init__(self, config: PinholeModelConfig | None = None) -> None:
        self.config = config or PinholeModelConfig()

    def estimate(self, sh_px: float, fx_px: float) -> MonocularEstimate:
        bad = _bad_length(sh_px)
        if bad is None and not (math.isfinite(fx_px) and fx_px > 0):
            bad = f"focal length {fx_px} px is not a positive number"
        if bad is not None:
            return MonocularEstimate(self.name, sh_px, None, None, bad)
        c = self.config
        d = fx_px * c.sh_length_m / sh_px
        # Relative errors add in quadrature: dd/d = sqrt((dL/L)^2 + (dx/x)^2).
        rel = math.hypot(c.relative_sigma, c.keypoint_px_sigma / sh_px)
        return MonocularEstimate(self.name, sh_px, d, d * rel)

    def distance_m(self, sh_px: float, fx_px: float) -> float:
        est = self.estimate(sh_px, fx_px)
        if est.distance_m is None:
            raise _out_of_range(est.reason)
        return est.distance_m


class PaperModel:
    """The paper's eq. 1, in metres, with its domain checked."""

    name = "paper"

    def __init__(self, config: PaperModelConfig | None = None) -> None:
        self.config = config or PaperModelConfig()
        c = self.config
        # eq. 1's upper branch reaches zero distance at x = b + exp(-c / a).
        self.max_px = c.high.b + math.exp(-c.high.c / c.high.a) if c.high.a < 0 else math.inf
        self.min_px = c.low.b

    def _x(self, sh_px: float, fx_px: float) -> float:
        ref = self.config.reference_fx_px
        if ref is None:
            return sh_px
        return sh_px * ref / fx_px

    def estimate(self, sh_px: float, fx_px: float) -> MonocularEstimate:
        bad = _bad_length(sh_px)
        if bad is not None:
            return MonocularEstimate(self.name, sh_px, None, None, bad)
        c = self.config
        x = self._x(sh_px, fx_px)
        if x <= self.min_px:
            return MonocularEstimate(
                self.name,
                sh_px,
                None,
                None,
                f"S-H length {x:.1f} px is out of the paper model's range (> {self.min_px:g} px)",
            )
        if x >= self.max_px:
            return MonocularEstimate(
                self.name,
                sh_px,
                None,
                None,
                f"S-H length {x:.1f} px is out of the paper model's range (< {self.max_px:.1f} px)",
            )
        branch = c.low if x < c.split_px else c.high
        d = branch.distance_cm(x) / 100.0
        # sigma: body-size spread (relative) and pixel noise through the slope |dd/dx|.
        px_term = abs(branch.slope_cm_per_px(x)) / 100.0 * c.keypoint_px_sigma
        sigma = math.hypot(c.relative_sigma * d, px_term)
        return MonocularEstimate(self.name, sh_px, d, sigma)

    def distance_m(self, sh_px: float, fx_px: float) -> float:
        est = self.estimate(sh_px, fx_px)
        if est.distance_m is None:
            raise _out_of_range(est.reason)
        return est.distance_m


def build_model(config: MonocularConfig, kind: str | None = None) -> MonocularModel:
    """The model `kind` names (default `config.kind`)."""
    name = config.kind if kind is None else kind
    if name == "pinhole":
        return PinholeModel(config.pinhole)
    if name == "paper":
        return PaperModel(config.paper)
    raise ValueError(f"unknown monocular model {name!r}; known models: paper, pinhole")


def _pairs(sh_px: ArrayLike, distance_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(sh_px, dtype=np.float64).ravel()
    d = np.asarray(distance_m, dtype=np.float64).ravel()
    if x.shape != d.shape:
        raise ValueError(f"sh_px and distance_m differ in length: {x.size} and {d.size}")
    good = np.isfinite(x) & np.isfinite(d) & (x > 0) & (d > 0)
    if not np.all(good):
        bad = int(np.flatnonzero(~good)[0])
        raise ValueError(
            f"pair {bad} is not two positive numbers: sh_px={x[bad]}, distance_m={d[bad]}"
        )
    return x, d


@dataclass(frozen=True)
class PinholeFit:
    """A fitted pinhole model: L (m), residual RMS (m), pairs used."""

    config: PinholeModelConfig
    rms_m: float
    n: int


def fit_pinhole(
    sh_px: ArrayLike,
    distance_m: ArrayLike,
    fx_px: float | ArrayLike,
    base: PinholeModelConfig | None = None,
) -> PinholeFit:
    """Least-squares L for d = fx L / x: L = sum(d u) / sum(u^2), u = fx / x (closed form)."""
    x, d = _pairs(sh_px, distance_m)
    if x.size < 1:
        raise ValueError("need at least one (sh_px, distance_m) pair to fit the pinhole model")
    fx = np.broadcast_to(np.asarray(fx_px, dtype=np.float64), x.shape)
    if not np.all(np.isfinite(fx) & (fx > 0)):
        raise ValueError("fx_px must be positive")
    u = fx / x
    length_m = float(np.dot(d, u) / np.dot(u, u))
    rms = float(np.sqrt(np.mean((d - length_m * u) ** 2)))
    cfg = replace(base or PinholeModelConfig(), sh_length_m=length_m)
    return PinholeFit(cfg, rms, int(x.size))


@dataclass(frozen=True)
class PaperFit:
    """A fitted eq.-1 model. `kept`: branches left at the base values (too few pairs)."""

    config: PaperModelConfig
    rms_m: float
    n: int
    kept: tuple[str, ...]


MIN_PAIRS_PER_BRANCH = 4


def _fit_branch(x: np.ndarray, d_cm: np.ndarray, start: LogBranch) -> LogBranch:
    from scipy.optimize import curve_fit

    def f(xx: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
        return a * np.log(xx - b) + c

    # b must stay below the smallest x of the branch (the log's argument stays positive).
    b_max = float(np.min(x)) - 1e-3
    b0 = min(start.b, b_max - 1.0)
    popt, _ = curve_fit(
        f,
        x,
        d_cm,
        p0=(start.a, b0, start.c),
        bounds=([-np.inf, -np.inf, -np.inf], [np.inf, b_max, np.inf]),
        maxfev=20000,
    )
    return LogBranch(float(popt[0]), float(popt[1]), float(popt[2]))


def fit_paper(
    sh_px: ArrayLike,
    distance_m: ArrayLike,
    base: PaperModelConfig | None = None,
    fx_px: float | None = None,
) -> PaperFit:
    """Fit eq. 1's (a, b, c) on each side of `base.split_px` (scipy `curve_fit`, cm).

    With `base.reference_fx_px` set, `fx_px` (the pairs' focal length) is required and the
    lengths are rescaled to the reference focal length first, as the model does.
    A branch with fewer than 4 pairs keeps its `base` coefficients and is named in `kept`.
    """
    raw, d = _pairs(sh_px, distance_m)
    cfg = base or PaperModelConfig()
    fx_used = 1.0
    x = raw
    if cfg.reference_fx_px is not None:
        if fx_px is None or not fx_px > 0:
            raise ValueError("fx_px is required to fit a paper model with reference_fx_px set")
        fx_used = float(fx_px)
        x = raw * cfg.reference_fx_px / fx_used
    if x.size < MIN_PAIRS_PER_BRANCH:
        raise ValueError(
            f"need at least {MIN_PAIRS_PER_BRANCH} (sh_px, distance_m) pairs to fit the paper "
            f"model, got {x.size}"
        )
    kept: list[str] = []
    branches: dict[str, LogBranch] = {}
    for name, mask, start in (
        ("low", x < cfg.split_px, cfg.low),
        ("high", x >= cfg.split_px, cfg.high),
    ):
        if np.count_nonzero(mask) < MIN_PAIRS_PER_BRANCH:
            kept.append(name)
            branches[name] = start
        else:
            branches[name] = _fit_branch(x[mask], d[mask] * 100.0, start)
    fitted = replace(cfg, low=branches["low"], high=branches["high"])
    model = PaperModel(fitted)
    pred = np.array([_or_nan(model.estimate(float(xi), fx_used).distance_m) for xi in raw])
    rms = float(np.sqrt(np.nanmean((pred - d) ** 2)))
    return PaperFit(fitted, rms, int(x.size), tuple(kept))


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else value


def estimates_for_all(
    sh_px: float, fx_px: float, config: MonocularConfig
) -> Sequence[MonocularEstimate]:
    """Both models' estimates (for reports such as `cbgraph frame`)."""
    return [build_model(config, k).estimate(sh_px, fx_px) for k in ("pinhole", "paper")]
