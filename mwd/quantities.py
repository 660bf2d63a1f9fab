"""Datasheet quantities: ``"<number> <unit>"`` text such as ``"4 deg/h"`` to SI, with the kind of unit checked.

Sensor presets are written in the units of datasheets (deg/h, deg/sqrt(h),
mg, ug/sqrt(Hz), ppm, ...). :func:`parse_quantity` reads one such value and
converts it to SI with the factors of :mod:`mwd.units`; every unit belongs
to one kind (:data:`UNITS`: angular rate, acceleration, angle random walk,
ratio, ...) and a key that takes one kind refuses a unit of another, so that
``bias: 4 ppm`` on a gyro is an error instead of a rate of 4e-6 rad/s.

Units are matched ignoring case and spaces; ``°`` may stand for ``deg``
and ``µ`` for ``u``.
"""

from __future__ import annotations

import math
import re

from .units import DEG, G0, HOUR

_SQRT_H = math.sqrt(HOUR)

#: unit kind -> {unit (lower case, no spaces): SI factor}; each kind lists its SI unit first
UNITS = {
    "angular rate": {"rad/s": 1.0, "deg/s": DEG, "deg/h": DEG / HOUR},
    "acceleration": {"m/s^2": 1.0, "g": G0, "mg": 1e-3 * G0, "ug": 1e-6 * G0},
    "velocity": {"m/s": 1.0},
    # white noise on a rate: rad/sqrt(s) = rad/s/sqrt(Hz)
    "angle random walk": {"rad/sqrt(s)": 1.0, "deg/sqrt(h)": DEG / _SQRT_H, "deg/s/sqrt(hz)": DEG,
                          "deg/h/sqrt(hz)": DEG / HOUR},
    "rate random walk": {"rad/s/sqrt(s)": 1.0, "deg/h/sqrt(h)": DEG / HOUR / _SQRT_H},
    # white noise on a specific force: m/s/sqrt(s) = m/s^2/sqrt(Hz)
    "velocity random walk": {"m/s^2/sqrt(hz)": 1.0, "ug/sqrt(hz)": 1e-6 * G0, "mg/sqrt(hz)": 1e-3 * G0,
                             "m/s/sqrt(h)": 1.0 / _SQRT_H},
    "acceleration random walk": {"m/s^2/sqrt(s)": 1.0, "ug/sqrt(h)": 1e-6 * G0 / _SQRT_H},
    "ratio": {"1": 1.0, "ppm": 1e-6, "%": 1e-2},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": DEG, "arcsec": DEG / 3600},
    "angular rate per acceleration": {"rad/s/(m/s^2)": 1.0, "deg/h/(m/s^2)": DEG / HOUR, "deg/h/g": DEG / HOUR / G0,
                                      "deg/s/g": DEG / G0},
    "per acceleration": {"1/(m/s^2)": 1.0, "1/g": 1.0 / G0},
    "angular rate per degC": {"rad/s/degc": 1.0, "deg/h/degc": DEG / HOUR},
    "angular rate per degC^2": {"rad/s/degc^2": 1.0, "deg/h/degc^2": DEG / HOUR},
    "angular rate per degC/s": {"rad/s/(degc/s)": 1.0, "deg/h/(degc/s)": DEG / HOUR},
    "acceleration per degC": {"m/s^2/degc": 1.0, "ug/degc": 1e-6 * G0, "mg/degc": 1e-3 * G0},
    "acceleration per degC^2": {"m/s^2/degc^2": 1.0, "ug/degc^2": 1e-6 * G0},
    "acceleration per degC/s": {"m/s^2/(degc/s)": 1.0, "ug/(degc/s)": 1e-6 * G0},
    "ratio per degC": {"1/degc": 1.0, "ppm/degc": 1e-6},
    "time": {"s": 1.0, "min": 60.0, "h": HOUR},
    "temperature": {"degc": 1.0},
    "temperature gradient": {"degc/m": 1.0},
    "magnetic flux density": {"nt": 1.0, "ut": 1e3},
    "frequency": {"hz": 1.0},
}
_KIND_OF = {unit: kind for kind, units in UNITS.items() for unit in units}
_ALL = {unit: factor for units in UNITS.values() for unit, factor in units.items()}


def _normalise(unit: str) -> str:
    unit = unit.replace(" ", "").replace("°c", "degc").replace("°C", "degc").replace("µ", "u").lower()
    return unit.replace("°", "deg").replace("√", "sqrt")


def unit_kind(unit: str) -> str | None:
    """The kind (a key of :data:`UNITS`) of ``unit``, or None for an unknown unit."""
    return _KIND_OF.get(_normalise(unit))


def parse_quantity(text, where: str, kind=None) -> float:
    """SI value of a ``"<number> <unit>"`` string such as ``"4 deg/h"``.

    Parameters
    ----------
    text : str
        The value as written; a bare number is refused (it has no unit).
    where : str
        Prefix of error messages, e.g. ``"stim300.yaml: gyro.bias"``.
    kind : str or tuple of str, optional
        The kind(s) of unit accepted (keys of :data:`UNITS`); any kind when None.

    Returns
    -------
    float
        The value in SI units (the first unit of its kind in :data:`UNITS`).

    Raises
    ------
    ValueError
        ``"<where>: ..."`` for a missing or unknown unit, a unit of another
        kind, or a number that is not finite.
    """
    if isinstance(text, bool) or not isinstance(text, str):
        raise ValueError(f"{where}: {text!r} needs a unit, e.g. '4 deg/h' (numbers alone are not accepted)")
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(.*?)\s*", text)
    if not m or not m.group(2):
        raise ValueError(f"{where}: {text!r} needs a number and a unit, e.g. '4 deg/h'")
    try:
        value = float(m.group(1))
    except ValueError:
        raise ValueError(f"{where}: {m.group(1)!r} is not a number") from None
    unit = _normalise(m.group(2))
    if unit not in _ALL:
        raise ValueError(f"{where}: unknown unit {m.group(2)!r} in {text!r}")
    if kind is not None:
        kinds = (kind,) if isinstance(kind, str) else tuple(kind)
        if _KIND_OF[unit] not in kinds:
            examples = ", ".join(u for k in kinds for u in list(UNITS[k])[:3])
            raise ValueError(f"{where}: {text!r} is in a unit of {_KIND_OF[unit]}; this key takes "
                             f"{' or '.join(kinds)} (e.g. {examples})")
    if not math.isfinite(value):
        raise ValueError(f"{where}: {text!r} is not finite")
    return value * _ALL[unit]
