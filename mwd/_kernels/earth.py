"""The WGS-84 formulas of :mod:`mwd.earth`, compiled: each is the NumPy module's own function.

:mod:`mwd.earth` writes them as scalar arithmetic that numba compiles, so
the kernels and the NumPy functions share one source.
"""

from numba import njit

from .. import earth

#: :func:`mwd.earth.normal_gravity` compiled: WGS-84 normal gravity (m/s^2) at latitude (rad), height (m)
gravity = njit(cache=True, inline="always")(earth.normal_gravity)
#: :func:`mwd.earth.radii_of_curvature` compiled: ``R_M, R_N`` (m) at latitude (rad)
radii = njit(cache=True, inline="always")(earth.radii_of_curvature)
#: :func:`mwd.earth.earth_rate_components` compiled: North and Up Earth rate (rad/s) at latitude (rad)
earth_rate = njit(cache=True, inline="always")(earth.earth_rate_components)
#: :func:`mwd.earth.transport_rate_components` compiled: ENU transport rate (rad/s) from lat, h, v_E, v_N
transport_rate = njit(cache=True, inline="always")(earth.transport_rate_components)
#: :func:`mwd.earth.ecef_components` compiled: ECEF x, y, z (m) from lat, lon (rad), h (m)
ecef = njit(cache=True, inline="always")(earth.ecef_components)
#: :func:`mwd.earth.geodetic_components` compiled: lat, lon (rad), h (m) from ECEF x, y, z and an iteration count
geodetic = njit(cache=True, inline="always")(earth.geodetic_components)


@njit(cache=True, inline="always")
def nav_rates(lat, h, ve, vn, out_ie, out_en):
    """Earth rate and transport rate in ENU (rad/s) into ``out_ie``, ``out_en`` (3,) at latitude (rad),
    height (m), East and North velocity (m/s): :func:`mwd.earth.earth_rate_n` and
    :func:`mwd.earth.transport_rate_n` of one state."""
    wie = earth_rate(lat)
    wen = transport_rate(lat, h, ve, vn)
    out_ie[0], out_ie[1], out_ie[2] = 0.0, wie[0], wie[1]
    out_en[0], out_en[1], out_en[2] = wen[0], wen[1], wen[2]


@njit(cache=True)
def local_nev(lat, lon, h, r0, Cen, out):
    """North, East, TVD (m) into ``out`` (3,) of one geodetic position about an origin with ECEF position
    ``r0`` (3,) and ECEF-to-ENU DCM ``Cen`` (3, 3): :func:`mwd.earth.local_from_geodetic` of one point."""
    e = ecef(lat, lon, h)
    x, y, z = e[0] - r0[0], e[1] - r0[1], e[2] - r0[2]
    out[0] = Cen[1, 0] * x + Cen[1, 1] * y + Cen[1, 2] * z
    out[1] = Cen[0, 0] * x + Cen[0, 1] * y + Cen[0, 2] * z
    out[2] = -(Cen[2, 0] * x + Cen[2, 1] * y + Cen[2, 2] * z)


#: :func:`mwd.earth.C_en_rows` compiled: rows of the ECEF-to-ENU DCM at lat, lon (rad)
C_en_rows = njit(cache=True)(earth.C_en_rows)


@njit(cache=True, inline="always")
def C_en_into(lat, lon, out):
    """ECEF-to-ENU DCM (3, 3) at latitude, longitude (rad) into ``out``: :func:`mwd.earth.C_en`."""
    r = C_en_rows(lat, lon)
    out[0, 0], out[0, 1], out[0, 2] = r[0][0], r[0][1], r[0][2]
    out[1, 0], out[1, 1], out[1, 2] = r[1][0], r[1][1], r[1][2]
    out[2, 0], out[2, 1], out[2, 2] = r[2][0], r[2][1], r[2][2]
