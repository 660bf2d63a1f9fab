"""The magnetic MWD survey and the geomagnetic reference field.

Two halves:

* the survey of thesis eqs. 1.1-1.3 (after ElGizawy 2009): inclination and
  gravity toolface from the accelerometer triad, magnetic azimuth from the
  magnetometer triad rotated into the horizontal plane, and the inverse
  (sensor readings from inclination, azimuth, toolface and the field);
* the reference field (declination, dip, total field) from the 14th
  generation International Geomagnetic Reference Field, evaluated offline
  by :mod:`ppigrf`, valid from 1900-01-01 to 2030-01-01.

Sign conventions. Body axes as in :mod:`mwd.attitude` (``y`` along the tool
axis toward the bit, ``z`` to the high side and ``x`` to the right side at
toolface 0). Accelerometers read specific force as a unit at rest does:
``+g`` upward, so in a vertical hole ``f_b = (0, -g, 0)``. With that sign
the thesis' eqs. 1.1-1.3 read

* ``I = atan2(sqrt(fx^2 + fz^2), -fy)``                        (eq. 1.1)
* ``T = atan2(-fx, fz)``                                       (eq. 1.2)
* ``A_m = atan2(-(Bx cos T + Bz sin T),
  By sin I + cos I (Bz cos T - Bx sin T))``                  (eq. 1.3)

The thesis prints eq. 1.1 with ``fy`` in the denominator (with the
up-positive specific force the tool axis reads ``-g cos I``), and eq. 1.3 as
``atan[(Bz sin T - Bx cos T) / (By sin I + cos I (Bz cos T + Bx sin T))]``,
which is the form above with the toolface measured the other way round: its
printed eqs. 1.2 and 1.3 use opposite toolface senses. This module keeps
eq. 1.2's sense throughout. Magnetic flux density is in nT, dip is positive downward (northern
hemisphere), declination positive east.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np

from .attitude import C_bn_from_inc_azi_tf
from .earth import SurfaceLocation, T_NEV_ENU
from .units import wrap_2pi, wrap_pi

#: first and last dates the IGRF-14 coefficients cover
IGRF_VALID_FROM = _dt.date(1900, 1, 1)
IGRF_VALID_TO = _dt.date(2030, 1, 1)
#: columns of a sensor-survey file
SENSOR_COLUMNS = ("fx", "fy", "fz", "Bx", "By", "Bz")


def parse_date(date) -> _dt.date:
    """A :class:`datetime.date` from a date, datetime or ``YYYY-MM-DD`` string, checked against IGRF-14."""
    if isinstance(date, _dt.datetime):
        d = date.date()
    elif isinstance(date, _dt.date):
        d = date
    else:
        try:
            d = _dt.date.fromisoformat(str(date))
        except ValueError as exc:
            why = f" ({exc})" if len(str(date)) == 10 and str(date)[4::3] == "--" else ""  # e.g. day out of range
            raise ValueError(f"date: {date!r} is not a date of the form YYYY-MM-DD{why}") from None
    if not (IGRF_VALID_FROM <= d <= IGRF_VALID_TO):
        raise ValueError(f"date: {d.isoformat()} is outside the IGRF-14 model's range "
                         f"{IGRF_VALID_FROM.isoformat()} to {IGRF_VALID_TO.isoformat()}")
    return d


@dataclass(frozen=True)
class MagneticField:
    """The geomagnetic field at a place and date.

    Attributes
    ----------
    declination : float
        Angle from true north to magnetic north, positive east (rad).
    dip : float
        Inclination of the field below the horizontal, positive down (rad).
    total : float
        Total field intensity (nT).
    """

    declination: float
    dip: float
    total: float

    @property
    def b_nev(self):
        """Field vector in North, East, Vertical-down (nT), shape (3,)."""
        ch = self.total * np.cos(self.dip)
        return np.array([ch * np.cos(self.declination), ch * np.sin(self.declination), self.total * np.sin(self.dip)])

    @property
    def horizontal(self):
        """Horizontal intensity (nT)."""
        return self.total * np.cos(self.dip)

    @classmethod
    def from_nev(cls, b_nev):
        b = np.asarray(b_nev, dtype=float)
        return cls(float(np.arctan2(b[1], b[0])), float(np.arctan2(b[2], np.hypot(b[0], b[1]))),
                   float(np.linalg.norm(b)))


def _off_pole(lat_deg):
    """Latitude(s) in degrees with +-90 moved one floating-point step toward the equator.

    At a geographic pole the field's north and east components are those of
    the limit along the given meridian (see :func:`igrf_field`); one step of
    1.4e-14 deg (1.6 nm) off the pole gives that limit to rounding, where
    the model's east component is 0/0 on the pole itself.
    """
    lat = np.asarray(lat_deg, dtype=float)
    out = np.where(np.abs(lat) == 90.0, np.copysign(np.nextafter(90.0, 0.0), lat), lat)
    return float(out) if out.ndim == 0 else out


def igrf_field(lat, lon, h, date) -> MagneticField:
    """IGRF-14 field at geodetic latitude, longitude (rad), ellipsoidal height (m) and date.

    At a geographic pole (latitude +-90 deg) north and east are not set by
    the place alone. This module takes them as the limit approached along
    the meridian of the given longitude, which is also the local ENU frame
    :func:`mwd.earth.C_en` builds there. Dip and total field do not depend
    on that choice; the declination does: at the north pole it grows by
    1 deg per degree of longitude, at the south pole it falls by 1 deg.

    Raises ValueError for a date outside 1900-2030 or a position off the
    globe.
    """
    import ppigrf

    d = parse_date(date)
    lat_deg, lon_deg = float(np.rad2deg(lat)), float(np.rad2deg(lon))
    if not (np.isfinite(lat_deg) and abs(lat_deg) <= 90):
        raise ValueError(f"lat: {lat_deg!r} deg is outside [-90, 90]")
    if not (np.isfinite(lon_deg) and abs(lon_deg) <= 360):
        raise ValueError(f"lon: {lon_deg!r} deg is outside [-360, 360]")
    if not (np.isfinite(h) and -1e4 < h < 1e7):
        raise ValueError(f"height_m: {h!r} is not a height between -10 km and 10,000 km")
    Be, Bn, Bu = ppigrf.igrf(lon_deg, _off_pole(lat_deg), h / 1000.0, _dt.datetime(d.year, d.month, d.day))
    return MagneticField.from_nev([float(np.ravel(Bn)[0]), float(np.ravel(Be)[0]), -float(np.ravel(Bu)[0])])


def igrf_nev(lat, lon, h, date) -> np.ndarray:
    """IGRF-14 field (nT) as North, East, Vertical-down at arrays of positions (rad, rad, m), ``(n, 3)``.

    One evaluation for all positions (the model file is read once); the same
    values as :func:`igrf_field` point by point (the poles included), and
    the same checks.
    """
    import ppigrf

    d = parse_date(date)
    lat_deg = np.rad2deg(np.atleast_1d(np.asarray(lat, dtype=float)))
    lon_deg = np.rad2deg(np.atleast_1d(np.asarray(lon, dtype=float)))
    h = np.atleast_1d(np.asarray(h, dtype=float))
    bad = ~(np.isfinite(lat_deg) & (np.abs(lat_deg) <= 90))
    if bad.any():
        raise ValueError(f"lat: {float(lat_deg[bad][0])!r} deg is outside [-90, 90]")
    bad = ~(np.isfinite(lon_deg) & (np.abs(lon_deg) <= 360))
    if bad.any():
        raise ValueError(f"lon: {float(lon_deg[bad][0])!r} deg is outside [-360, 360]")
    bad = ~(np.isfinite(h) & (h > -1e4) & (h < 1e7))
    if bad.any():
        raise ValueError(f"height_m: {float(h[bad][0])!r} is not a height between -10 km and 10,000 km")
    Be, Bn, Bu = ppigrf.igrf(lon_deg, _off_pole(lat_deg), h / 1000.0, _dt.datetime(d.year, d.month, d.day))
    return np.column_stack([np.ravel(Bn), np.ravel(Be), -np.ravel(Bu)])


def field_at(location: SurfaceLocation, date) -> MagneticField:
    """IGRF-14 field at a :class:`~mwd.earth.SurfaceLocation`."""
    return igrf_field(location.lat, location.lon, location.h, date)


def sensor_readings(inc, azi, tf, field: MagneticField, g=9.80665):
    """Accelerometer and magnetometer readings of a tool at rest (inverse of eqs. 1.1-1.3).

    Parameters
    ----------
    inc, azi, tf : float or arrays (n,)
        Inclination, *true* azimuth and gravity toolface (rad).
    field : MagneticField
        The field; pass ``declination=0`` to work in magnetic azimuth.
    g : float
        Gravity magnitude (m/s^2), e.g. :func:`mwd.earth.normal_gravity`.

    Returns
    -------
    f_b : array (..., 3)
        Specific force in body axes (m/s^2), ``+g`` upward.
    B_b : array (..., 3)
        Magnetic flux density in body axes (nT).
    """
    C_bn = C_bn_from_inc_azi_tf(inc, azi, tf)
    C_nb = np.swapaxes(C_bn, -1, -2)
    f_n = np.array([0.0, 0.0, g])
    b_n = T_NEV_ENU @ field.b_nev
    return C_nb @ f_n, C_nb @ b_n


def survey_from_readings(f_b, B_b):
    """Inclination, magnetic azimuth and gravity toolface (rad) from sensor readings, eqs. 1.1-1.3.

    Parameters
    ----------
    f_b : array (..., 3)
        Specific force (m/s^2), ``+g`` upward (a unit at rest).
    B_b : array (..., 3)
        Magnetic flux density (nT).

    Returns
    -------
    inc, azi_mag, tf : arrays (...)
        Inclination in [0, pi], magnetic azimuth and toolface in [0, 2 pi).
        Where the transverse specific force is exactly zero (a vertical
        hole) the gravity toolface does not exist: azimuth is then 0 and
        toolface is the magnetic toolface, the bearing of body ``z`` from
        magnetic north ``atan2(-Bx, Bz)`` (the rule of :mod:`mwd.attitude`).
    """
    f_b = np.asarray(f_b, dtype=float)
    B_b = np.asarray(B_b, dtype=float)
    fx, fy, fz = f_b[..., 0], f_b[..., 1], f_b[..., 2]
    Bx, By, Bz = B_b[..., 0], B_b[..., 1], B_b[..., 2]
    trans = np.hypot(fx, fz)
    inc = np.arctan2(trans, -fy)
    tf = np.arctan2(-fx, fz)
    ct, st = np.cos(tf), np.sin(tf)
    azi = np.arctan2(-(Bx * ct + Bz * st), By * np.sin(inc) + np.cos(inc) * (Bz * ct - Bx * st))
    vertical = trans <= 1e-12 * np.maximum(np.abs(fy), 1e-300)
    tf = np.where(vertical, np.arctan2(-Bx, Bz), tf)
    azi = np.where(vertical, 0.0, azi)
    return inc, wrap_2pi(azi), wrap_2pi(tf)


def true_azimuth(azi_mag, declination):
    """True azimuth (rad) in [0, 2 pi) from magnetic azimuth and declination (east positive)."""
    return wrap_2pi(np.asarray(azi_mag) + declination)


def survey_quality(f_b, B_b):
    """Survey quality-control values: total gravity (m/s^2), total field (nT) and dip (rad).

    Compared with the reference field they flag a bad survey (magnetic
    interference changes total field and dip; motion changes total gravity).
    """
    f_b = np.asarray(f_b, dtype=float)
    B_b = np.asarray(B_b, dtype=float)
    g = np.linalg.norm(f_b, axis=-1)
    b = np.linalg.norm(B_b, axis=-1)
    # f points up, so f.B = -g B sin(dip)
    dip = np.arcsin(np.clip(-np.sum(f_b * B_b, axis=-1) / (g * b), -1.0, 1.0))
    return g, b, dip


def azimuth_error_from_axial_interference(inc, azi_mag, field: MagneticField, delta_b_axial, tf=0.0):
    """Azimuth error (rad) caused by a drill-string field along the tool axis.

    Magnetised drill string above and below the non-magnetic collar adds a
    field ``delta_b_axial`` (nT) along body ``y``. The readings are built
    with :func:`sensor_readings`, the bias is added and eq. 1.3 solved again;
    the result (measured minus true) is wrapped to (-pi, pi]. To first order
    it is ``-delta_b sin I sin A_m / B_h`` (the axial-interference term of
    Williamson 2000): it vanishes in a vertical hole and along magnetic
    north-south and is worst for east-west holes at high inclination.
    """
    mag = MagneticField(0.0, field.dip, field.total)
    f_b, B_b = sensor_readings(inc, azi_mag, tf, mag)
    B_b = B_b + np.stack([np.zeros_like(B_b[..., 1]), np.full_like(B_b[..., 1], delta_b_axial),
                          np.zeros_like(B_b[..., 1])], axis=-1)
    _, azi, _ = survey_from_readings(f_b, B_b)
    d = azi - np.asarray(azi_mag)
    d = wrap_pi(d)
    # in a vertical hole azimuth is undefined; the error's limit there is 0
    return np.where(np.sin(inc) == 0.0, 0.0, d)
