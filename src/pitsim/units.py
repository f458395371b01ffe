"""Units at the boundary: values with units ("40 mph", "260 deg/s") become SI floats here."""

from functools import lru_cache
from numbers import Real

import pint


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    return pint.UnitRegistry()


@lru_cache(maxsize=256)
def _factor(input_unit: str, si_unit: str) -> float:
    """Multiplier from input_unit to si_unit (every unit here is multiplicative)."""
    return float(registry().Quantity(1.0, input_unit).to(si_unit).magnitude)


def to_si(value: object, input_unit: str, si_unit: str) -> float:
    """Convert a number given in ``input_unit`` or a string with its own unit to ``si_unit``.

    Raises ValueError with a message meant for a person when the value is not a quantity of
    the right kind.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a number in {input_unit}, got {value!r}")
    if isinstance(value, Real):
        return float(value) * _factor(input_unit, si_unit)
    if not isinstance(value, str):
        raise ValueError(f"expected a number in {input_unit} or a string such as "
                         f"'1 {input_unit}', got {value!r}")
    try:
        quantity = registry().Quantity(value.strip())
    except Exception as exc:  # pint raises several kinds of errors for unparsable text
        kind = "a number" if input_unit == "dimensionless" else f"a quantity in {input_unit}"
        raise ValueError(f"cannot read {value!r} as {kind}") from exc
    if isinstance(quantity, Real):
        return float(quantity) * _factor(input_unit, si_unit)
    if not quantity.is_compatible_with(si_unit):
        raise ValueError(f"{value!r} is not convertible to {input_unit}")
    return float(quantity.to(si_unit).magnitude)


def from_si(value: float, input_unit: str, si_unit: str) -> float:
    """The SI value expressed in the unit a person gives it in."""
    ureg = registry()
    return float(ureg.Quantity(value, si_unit).to(input_unit).magnitude)
