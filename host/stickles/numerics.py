"""Constants of the numerical recipe shared by both engines (docs/physics.md §5).

Every constant is computed in float64 and rounded once to the working precision;
the OpenCL engine passes the very same values to the kernel as hex literals.
"""

import math
from decimal import Decimal
from typing import Any

import numpy as np

PRECISIONS: dict[str, type[np.floating[Any]]] = {
    "float32": np.float32,
    "float64": np.float64,
}

# Taylor terms of the sincos polynomials: sin uses S1..S_m, cos C2..C_{m+1}.
SINCOS_TERMS = {"float32": 4, "float64": 7}

BALANCE_EPS = 1e-6  # m: centre of mass this close to the hull is balanced
HULL_EPS = 1e-5  # m: a contact this far beyond q means q is inside the hull

# pi/2 to 40 digits: the tail below the working precision's pi/2 (PIO2_LO)
_PIO2 = Decimal("1.570796326794896619231321691639751442099")


def dtype_of(precision: str) -> type[np.floating[Any]]:
    """The numpy scalar type of a precision name, or a clear error."""
    from .errors import StickleError

    if precision not in PRECISIONS:
        raise StickleError(
            f"unknown precision {precision!r}: use one of {', '.join(PRECISIONS)}"
        )
    return PRECISIONS[precision]


def constants(precision: str) -> dict[str, float]:
    """Named constants of the recipe, rounded to `precision`, as Python floats."""
    dt = dtype_of(precision)
    m = SINCOS_TERMS[precision]
    pio2_hi = float(dt(math.pi / 2))
    values = {
        "PIO4": math.pi / 4,
        "PIO4_3": 3 * math.pi / 4,
        "PIO2_HI": pio2_hi,
        "PIO2_LO": float(_PIO2 - Decimal(pio2_hi)),
        "BALANCE_EPS": BALANCE_EPS,
        "HULL_EPS": HULL_EPS,
        "HALF": 0.5,
        "BIG": 1e30,  # above any squared distance: the hull scan's start value
    }
    for i in range(1, m + 1):
        values[f"S{i}"] = (-1) ** i / math.factorial(2 * i + 1)
    for i in range(2, m + 2):
        values[f"C{i}"] = (-1) ** i / math.factorial(2 * i)
    return {k: float(dt(v)) for k, v in values.items()}


def hex_literal(value: float, precision: str) -> str:
    """An exact OpenCL C literal for `value` (already representable)."""
    text = float(value).hex()
    return f"({text}f)" if precision == "float32" else f"({text})"


def select_max(a, b):
    """max as the kernel's ternary `a > b ? a : b` (the same signed zeros)."""
    return np.where(a > b, a, b)


def select_min(a, b):
    """min as the kernel's ternary `a < b ? a : b`."""
    return np.where(a < b, a, b)
