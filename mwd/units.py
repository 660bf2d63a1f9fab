"""Named unit factors. Multiply by a factor to go *to* SI, divide to leave it.

Example: ``inc = inc_deg * DEG`` and ``inc_deg = inc / DEG``.
"""

import math

TWO_PI = 2.0 * math.pi

#: one degree in radians
DEG = math.pi / 180.0
#: one international foot in metres
FT = 0.3048
#: one hour in seconds
HOUR = 3600.0
#: standard gravity (CGPM 1901) in m/s^2, for datasheet units such as mg
G0 = 9.80665
#: one nanotesla in tesla (the package keeps magnetic fields in nT)
NT = 1e-9

#: course length to which dogleg severity is referred, per unit system
DLS_COURSE_LENGTH = {"m": 30.0, "ft": 100.0}
#: length of one unit in metres
LENGTH_UNIT = {"m": 1.0, "ft": FT}


def check_length_units(units: str) -> str:
    """Return ``units`` if it is ``"m"`` or ``"ft"``, else raise ValueError."""
    if units not in LENGTH_UNIT:
        raise ValueError(f"units: unknown length unit {units!r} (expected 'm' or 'ft')")
    return units


def wrap_pi(a):
    """Wrap angle(s) in radians to (-pi, pi].

    The one angle-wrapping formula of the package. It works on floats and
    NumPy arrays alike, and the compiled kernels compile this same function
    with ``numba.njit(wrap_pi)``.
    """
    return math.pi - ((math.pi - a) % TWO_PI)


def wrap_2pi(a):
    """Wrap angle(s) in radians to [0, 2 pi) (bearings, toolfaces)."""
    return a % TWO_PI


def length_text(x_m) -> str:
    """A length for prose: metres below 1 km (one decimal below 10 m), else km (one decimal below 10 km)."""
    if x_m < 1e3:
        return f"{x_m:.1f} m" if x_m < 10 else f"{x_m:.0f} m"
    x = x_m / 1e3
    return f"{x:.1f} km" if x < 10 else f"{x:.0f} km"


def power_of_ten_text(x) -> str:
    """10 to the exponent of positive ``x`` rounded up, as text with superscripts: 3e-9 -> "10⁻⁸"."""
    e = str(int(math.ceil(math.log10(x))))
    return "10" + e.translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
