"""The range of every numeric config key, kept on the dataclass field that holds it.

`bounded(default, ...)` is `dataclasses.field(default=...)` with a `Bounds` in its metadata;
the YAML loader (`cbgraph.config.loader.build`) checks each value against it before the
dataclass is built, so that a bad value fails at load naming the file and the key, and the
config reference (`docs/config.md`) prints it. NaN is outside every range; infinity is
outside every range that does not name it as a bound.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["BOUNDS_KEY", "Bounds", "bounded", "bounded_required", "bounds_of"]

BOUNDS_KEY = "cbgraph.bounds"
T = TypeVar("T")


@dataclass(frozen=True)
class Bounds:
    """lo < value (or <=) and value < hi (or <=); None: no bound on that side."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def error(self, value: float) -> str | None:
        """Why `value` is out of range (None: in range)."""
        if math.isnan(value):
            return f"must be a number in {self}, got nan"
        if math.isinf(value) and not (
            (value > 0 and self.hi == math.inf) or (value < 0 and self.lo == -math.inf)
        ):
            return f"must be a finite number in {self}, got {value}"
        below = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        above = self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)
        if below or above:
            return f"must be in {self}, got {value!r}"
        return None

    def __str__(self) -> str:
        lo = "(-inf" if self.lo is None else f"{'(' if self.lo_open else '['}{self.lo:g}"
        hi = "inf)" if self.hi is None else f"{self.hi:g}{')' if self.hi_open else ']'}"
        return f"{lo}, {hi}"


def bounded(
    default: T,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> T:
    """A dataclass field with `default` whose values must lie in the given range
    (ge: >=, gt: >, le: <=, lt: <). Typed as the default so that the class reads as usual."""
    if (ge is not None and gt is not None) or (le is not None and lt is not None):
        raise TypeError("give at most one lower (ge, gt) and one upper (le, lt) bound")
    bounds = Bounds(
        lo=gt if gt is not None else ge,
        hi=lt if lt is not None else le,
        lo_open=gt is not None,
        hi_open=lt is not None,
    )
    if default is not None and isinstance(default, int | float) and not isinstance(default, bool):
        why = bounds.error(float(default))
        if why is not None:
            raise ValueError(f"default {default!r} {why}")
    field: Any = dataclasses.field(default=default, metadata={BOUNDS_KEY: bounds})
    return field  # type: ignore[no-any-return]


def bounded_required(
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> Any:
    """A dataclass field without a default whose values must lie in the given range."""
    return dataclasses.field(metadata={BOUNDS_KEY: _bounds(ge, gt, le, lt)})


def _bounds(ge: float | None, gt: float | None, le: float | None, lt: float | None) -> Bounds:
    if (ge is not None and gt is not None) or (le is not None and lt is not None):
        raise TypeError("give at most one lower (ge, gt) and one upper (le, lt) bound")
    return Bounds(
        lo=gt if gt is not None else ge,
        hi=lt if lt is not None else le,
        lo_open=gt is not None,
        hi_open=lt is not None,
    )


def bounds_of(field: dataclasses.Field[Any]) -> Bounds | None:
    """The `Bounds` of a dataclass field made by `bounded`, None for any other field."""
    value = field.metadata.get(BOUNDS_KEY)
    return value if isinstance(value, Bounds) else None
