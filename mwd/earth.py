"""WGS-84 Earth model and the conversions between geodetic and well coordinates.

Constants and the normal-gravity formula follow NIMA TR8350.2 (3rd ed., 2000),
chapter 3 (defining and derived parameters) and chapter 4 (Somigliana's
closed formula, eq. 4-1, and the height expansion, eq. 4-3). Radii of
curvature, Earth rate and transport rate in the ENU navigation frame follow
Noureldin et al. (2013), ch. 2 and 5, and Groves (2013), ch. 2.

Latitudes and longitudes are geodetic, in radians; heights are ellipsoidal,
in metres. Array arguments broadcast.

Each formula is written once here. The scalar ones (:func:`radii_of_curvature`,
:func:`normal_gravity`, :func:`earth_rate_components`,
:func:`transport_rate_components`, :func:`ecef_components`,
:func:`geodetic_components`, :func:`C_en_rows`) use only arithmetic and NumPy
functions that numba also compiles for floats, and are marked
``register_jitable`` (callable from compiled code): the kernels of
:mod:`mwd._kernels.earth` compile these same functions, and the array
functions here build on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba.core import types
from numba.extending import intrinsic, overload, register_jitable

#: semi-major axis a (m), TR8350.2 table 3.1
A = 6378137.0
#: flattening f, TR8350.2 table 3.1
F = 1.0 / 298.257223563
#: angular velocity of the Earth omega_ie (rad/s), TR8350.2 table 3.1
OMEGA_IE = 7.292115e-5
#: geocentric gravitational constant GM (m^3/s^2), TR8350.2 table 3.1
GM = 3.986004418e14
#: semi-minor axis b (m)
B = A * (1.0 - F)
#: first eccentricity squared e^2
E2 = F * (2.0 - F)
#: normal gravity at the equator (m/s^2), TR8350.2 table 3.4
GAMMA_E = 9.7803253359
#: normal gravity at the poles (m/s^2), TR8350.2 table 3.4
GAMMA_P = 9.8321849378
#: Somigliana's constant k = (b gamma_p)/(a gamma_e) - 1 as TR8350.2 table 3.4 prints it
K_SOMIGLIANA = 0.00193185265241
#: m = omega^2 a^2 b / GM, TR8350.2 table 3.4
M_RATIO = OMEGA_IE**2 * A**2 * B / GM


def sqrt(x):
    """Square root of a float or array, correctly rounded as IEEE 754 requires: ``np.sqrt``.

    Compiled for a float64 it is LLVM's ``llvm.sqrt`` intrinsic, the same
    correctly rounded root as the C library's ``sqrt`` that numba calls for
    ``np.sqrt`` and ``math.sqrt``, without that call's ``errno`` side
    effect: LLVM can then vectorise a loop over states that takes roots (the
    sigma-point kernel :func:`mwd._kernels.strapdown.propagate_sigma`).
    """
    return np.sqrt(x)


@intrinsic
def _llvm_sqrt(typingctx, x):
    """``llvm.sqrt.f64`` of a float64."""
    def codegen(context, builder, signature, args):
        return builder.call(builder.module.declare_intrinsic("llvm.sqrt", [args[0].type]), args)
    return types.float64(types.float64), codegen


@overload(sqrt)
def _sqrt_compiled(x):
    if isinstance(x, types.Float) and x.bitwidth == 64:
        return lambda x: _llvm_sqrt(x)
    return lambda x: np.sqrt(x)


@register_jitable(inline="always")
def radii_of_curvature(lat):
    """Meridian and prime-vertical radii of curvature.

    Parameters
    ----------
    lat : float or array
        Geodetic latitude (rad).

    Returns
    -------
    R_M, R_N : float or array
        Meridian radius ``a (1 - e^2) / (1 - e^2 sin^2 lat)^(3/2)`` and
        prime-vertical radius ``a / sqrt(1 - e^2 sin^2 lat)`` (m);
        Noureldin et al. (2013) eqs. 2.80-2.81, Groves (2013) eqs. 2.105-2.106.
        The power 3/2 is written ``w sqrt(w)``; the compiled kernels compile
        this function (:func:`mwd._kernels.earth.radii`).
    """
    w = 1.0 - E2 * np.sin(lat) ** 2
    return A * (1.0 - E2) / (w * sqrt(w)), A / sqrt(w)


@register_jitable(inline="always")
def normal_gravity(lat, h=0.0):
    """Magnitude of WGS-84 normal gravity at geodetic latitude and height.

    Somigliana's formula on the ellipsoid (TR8350.2 eq. 4-1) with the
    second-order height expansion of TR8350.2 eq. 4-3::

        gamma_h = gamma [1 - 2/a (1 + f + m - 2 f sin^2 lat) h + 3 h^2 / a^2]

    Parameters
    ----------
    lat : float or array
        Geodetic latitude (rad).
    h : float or array
        Ellipsoidal height (m); the expansion is meant for heights of a
        few tens of km at most, far more than any well.

    Returns
    -------
    float or array
        Normal gravity (m/s^2), positive; it points down the ellipsoidal
        normal. The compiled kernels compile this same function
        (:func:`mwd._kernels.earth.gravity`).
    """
    s2 = np.sin(lat) ** 2
    gamma = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / sqrt(1.0 - E2 * s2)
    return gamma * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


def gravity_n(lat, h=0.0):
    """Normal gravity vector in the ENU navigation frame, shape ``(..., 3)``."""
    g = np.asarray(normal_gravity(lat, h), dtype=float)
    out = np.zeros(g.shape + (3,))
    out[..., 2] = -g
    return out


@register_jitable(inline="always")
def earth_rate_components(lat):
    """North and Up components (rad/s) of the Earth rate in ENU; its East component is zero.

    Noureldin et al. (2013) eq. 5.2. Scalar or array ``lat`` (rad); the
    compiled kernels compile this same function.
    """
    return OMEGA_IE * np.cos(lat), OMEGA_IE * np.sin(lat)


def earth_rate_n(lat):
    """Earth rotation rate resolved in ENU: ``omega_ie^n = (0, w cos lat, w sin lat)``.

    Noureldin et al. (2013) eq. 5.2. Shape ``(..., 3)`` (rad/s).
    """
    lat = np.asarray(lat, dtype=float)
    out = np.zeros(lat.shape + (3,))
    out[..., 1], out[..., 2] = earth_rate_components(lat)
    return out


@register_jitable(inline="always")
def transport_rate_components(lat, h, v_e, v_n):
    """East, North and Up components (rad/s) of the transport rate ``omega_en^n`` in ENU.

    ``(-v_N/(R_M+h), v_E/(R_N+h), v_E tan(lat)/(R_N+h))``, Noureldin et al.
    (2013) eq. 5.8, from latitude (rad), height (m) and the East and North
    velocity (m/s); scalars or arrays. The compiled kernels compile this same
    function; ``tan(lat)`` is written ``sin(lat) / cos(lat)`` so that the
    mechanization step shares one sine and cosine among all its Earth terms.
    """
    R_M, R_N = radii_of_curvature(lat)
    return -v_n / (R_M + h), v_e / (R_N + h), v_e * np.sin(lat) / (np.cos(lat) * (R_N + h))


def transport_rate_n(lat, h, v_n):
    """Transport rate ``omega_en^n`` in ENU from the ENU velocity, shape ``(..., 3)`` (rad/s).

    :func:`transport_rate_components` stacked.

    Parameters
    ----------
    lat, h : float or array
        Geodetic latitude (rad) and height (m).
    v_n : array, shape (..., 3)
        Velocity (East, North, Up) in m/s.
    """
    v_n = np.asarray(v_n, dtype=float)
    out = np.empty(np.broadcast_shapes(np.shape(lat), v_n.shape[:-1]) + (3,))
    out[..., 0], out[..., 1], out[..., 2] = transport_rate_components(lat, h, v_n[..., 0], v_n[..., 1])
    return out


# --------------------------------------------------------------------------
# navigation (ENU) <-> well (North, East, TVD-down) axes: the only sign flip
# --------------------------------------------------------------------------

def nev_from_enu(x_enu):
    """Re-order an ENU vector (array ``(..., 3)``) into North, East, Vertical-down."""
    x = np.asarray(x_enu, dtype=float)
    return np.stack([x[..., 1], x[..., 0], -x[..., 2]], axis=-1)


def enu_from_nev(x_nev):
    """Re-order a North, East, Vertical-down vector (array ``(..., 3)``) into ENU."""
    x = np.asarray(x_nev, dtype=float)
    return np.stack([x[..., 1], x[..., 0], -x[..., 2]], axis=-1)


#: constant matrix with ``x_nev = T_NEV_ENU @ x_enu`` (it is its own inverse)
T_NEV_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


# --------------------------------------------------------------------------
# geodetic <-> ECEF <-> local
# --------------------------------------------------------------------------

@register_jitable(inline="always")
def ecef_components(lat, lon, h):
    """ECEF x, y, z (m) from geodetic coordinates (rad, rad, m), scalars or arrays.

    Groves (2013) eq. 2.112. The compiled kernels compile this same function.
    """
    _, R_N = radii_of_curvature(lat)
    cl = np.cos(lat)
    return (R_N + h) * cl * np.cos(lon), (R_N + h) * cl * np.sin(lon), ((1.0 - E2) * R_N + h) * np.sin(lat)


def ecef_from_geodetic(lat, lon, h):
    """ECEF position (m), shape ``(..., 3)``, from geodetic coordinates (rad, rad, m).

    Groves (2013) eq. 2.112 (:func:`ecef_components` stacked).
    """
    lat, lon, h = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lat, lon, h)))
    return np.stack(ecef_components(lat, lon, h), axis=-1)


#: second eccentricity squared e'^2 = e^2 / (1 - e^2)
EP2 = E2 / (1.0 - E2)


@register_jitable(inline="always")
def geodetic_components(x, y, z, iterations):
    """Geodetic latitude, longitude (rad) and height (m) from ECEF x, y, z (m), scalars or arrays.

    Bowring's iteration (Groves 2013, section C.2) from the parametric
    latitude, ``iterations`` times; the height by the formula valid at all
    latitudes. The compiled kernels compile this same function.
    """
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    beta = np.arctan2(z * A, p * B)
    lat = beta
    for _ in range(iterations):
        lat = np.arctan2(z + EP2 * B * np.sin(beta) ** 3, p - E2 * A * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - F) * np.sin(lat), np.cos(lat))
    sl = np.sin(lat)
    h = p * np.cos(lat) + z * sl - A * np.sqrt(1.0 - E2 * sl * sl)
    return lat, lon, h


def geodetic_from_ecef(r_e):
    """Geodetic latitude, longitude (rad) and height (m) from ECEF position ``(..., 3)``.

    Bowring's iteration (:func:`geodetic_components`); six iterations bring a
    point within a few km of the surface to well below a micrometre.
    """
    r = np.asarray(r_e, dtype=float)
    return geodetic_components(r[..., 0], r[..., 1], r[..., 2], 6)


@register_jitable
def C_en_rows(lat, lon):
    """Rows of :func:`C_en` (the East, North and Up axes in ECEF), each a triple, at latitude, longitude (rad).

    Groves (2013) eq. 2.150; the compiled kernels compile this same function.
    """
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return (-so, co, 0.0), (-sl * co, -sl * so, cl), (cl * co, cl * so, sl)


def C_en(lat, lon):
    """DCM ``C_ne`` transposed: rows are the ENU axes in ECEF, so ``x_n = C_en @ x_e``.

    Latitude and longitude (rad) scalars or arrays (broadcast); shape ``(..., 3, 3)``.
    """
    rows = C_en_rows(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def normalize_longitude_deg(lon_deg, name="lon_deg"):
    """Longitude in degrees in [-180, 180] from one in [-180, 180] or [0, 360].

    Longitudes east of 180 deg become negative (west): ``190 -> -170``,
    ``360 -> 0``; ``180`` stays ``180``. Works on floats and arrays.

    Parameters
    ----------
    lon_deg : float or array
        Longitude (deg, east positive), in [-180, 360].
    name : str
        The longitude's name in messages (an option or key).

    Raises
    ------
    ValueError
        For a value that is not finite or lies outside [-180, 360].
    """
    lon = np.asarray(lon_deg, dtype=float)
    bad = ~(np.isfinite(lon) & (lon >= -180.0) & (lon <= 360.0))
    if bad.any():
        raise ValueError(f"{name}: {float(lon[bad].flat[0])!r} is outside [-180, 360] degrees")
    out = np.where(lon > 180.0, lon - 360.0, lon)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class SurfaceLocation:
    """The surface location (well reference point) that local coordinates refer to.

    Attributes
    ----------
    lat, lon : float
        Geodetic latitude and longitude (rad).
    h : float
        Ellipsoidal height (m). TVD is measured down from this point.
    """

    lat: float
    lon: float
    h: float = 0.0

    @classmethod
    def from_degrees(cls, lat_deg: float, lon_deg: float, h_m: float = 0.0) -> "SurfaceLocation":
        """Build from latitude and longitude in degrees, checking their ranges.

        Longitude may be given in [-180, 180] or in [0, 360] (east of 180 deg
        as the NOAA and BGS tables give it); see :func:`normalize_longitude_deg`.
        """
        if not np.isfinite(lat_deg) or abs(lat_deg) > 90.0:
            raise ValueError(f"lat_deg: {lat_deg!r} is outside [-90, 90] degrees")
        lon_deg = normalize_longitude_deg(lon_deg)
        if not np.isfinite(h_m):
            raise ValueError(f"h_m: {h_m!r} is not a finite height")
        return cls(np.deg2rad(lat_deg), np.deg2rad(lon_deg), float(h_m))


def local_from_geodetic(lat, lon, h, origin: SurfaceLocation):
    """North, East, TVD (m) about ``origin`` from geodetic coordinates.

    The local frame is the plane tangent to the ellipsoid at the origin
    (exact, through ECEF); TVD is positive down. Returns an array ``(..., 3)``
    with columns North, East, TVD.
    """
    r0 = ecef_from_geodetic(origin.lat, origin.lon, origin.h)
    d = ecef_from_geodetic(lat, lon, h) - r0
    enu = d @ C_en(origin.lat, origin.lon).T
    return nev_from_enu(enu)


def geodetic_from_local(nev, origin: SurfaceLocation):
    """Geodetic latitude, longitude (rad) and height (m) from North, East, TVD about ``origin``.

    Inverse of :func:`local_from_geodetic`.
    """
    enu = enu_from_nev(nev)
    r0 = ecef_from_geodetic(origin.lat, origin.lon, origin.h)
    r = r0 + enu @ C_en(origin.lat, origin.lon)
    return geodetic_from_ecef(r)
