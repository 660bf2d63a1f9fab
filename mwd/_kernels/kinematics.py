"""Kernel of :func:`mwd.kinematics.reference_trajectory`: geodetic position, velocity and attitude per sample.

The body axes are :func:`mwd.attitude.body_axes_nev`, the geodetic
coordinates :func:`mwd.earth.geodetic_components` and the local DCM
:func:`mwd.earth.C_en_rows`, all compiled from the NumPy modules' source.
"""

import numpy as np
from numba import njit, prange

from .. import attitude
from .attitude import quat_from_C3
from .earth import C_en_into, geodetic

_body_axes_nev = njit(cache=True)(attitude.body_axes_nev)

#: samples per task of the parallel per-sample kernels
_CHUNK = 16384
#: Bowring iterations: two give < 1e-13 rad within 10 km of the surface
_BOWRING_ITERATIONS = 2


@njit(cache=True, parallel=True)
def reference_kernel(t_nev, pos_nev, inc, azi, tf, md_rate, lat0, lon0, h0, r0, C_en0):
    """Geodetic position, local-ENU velocity and attitude quaternion for each sample.

    ``t_nev``/``pos_nev`` (n, 3) are the path tangent and position in the
    tangent plane at the surface (NEV, m), ``inc, azi, tf`` (n,) the plan's
    angles (rad), ``md_rate`` (n,) the MD rate (m/s), ``r0`` (3,) the surface
    location in ECEF (m) and ``C_en0`` (3, 3) its ECEF-to-ENU DCM.
    Returns ``lat, lon, h`` (n,), ``v_n`` (n, 3), ``q_bn`` (n, 4).
    """
    n = inc.size
    lat = np.empty(n)
    lon = np.empty(n)
    h = np.empty(n)
    v_n = np.empty((n, 3))
    q = np.empty((n, 4))
    n_chunks = (n + _CHUNK - 1) // _CHUNK
    for c in prange(n_chunks):  # samples are independent; scratch matrices per chunk
        _reference_chunk(c * _CHUNK, min(n, (c + 1) * _CHUNK), t_nev, pos_nev, inc, azi, tf, md_rate, r0, C_en0,
                         lat, lon, h, v_n, q)
    return lat, lon, h, v_n, q


@njit(cache=True)
def _reference_chunk(i0, i1, t_nev, pos_nev, inc, azi, tf, md_rate, r0, C_en0, lat, lon, h, v_n, q):
    Cb0 = np.empty((3, 3))
    R = np.empty((3, 3))
    Cb = np.empty((3, 3))
    Ce = np.empty((3, 3))
    for i in range(i0, i1):
        axes = _body_axes_nev(inc[i], azi[i], tf[i])
        # columns x, y=t, z in ENU of the surface tangent frame
        for b in range(3):
            Cb0[0, b], Cb0[1, b], Cb0[2, b] = axes[b][1], axes[b][0], -axes[b][2]
        # position: tangent-plane ENU -> ECEF -> geodetic (Bowring)
        e, nn, u = pos_nev[i, 1], pos_nev[i, 0], -pos_nev[i, 2]
        px = r0[0] + C_en0[0, 0] * e + C_en0[1, 0] * nn + C_en0[2, 0] * u
        py = r0[1] + C_en0[0, 1] * e + C_en0[1, 1] * nn + C_en0[2, 1] * u
        pz = r0[2] + C_en0[0, 2] * e + C_en0[1, 2] * nn + C_en0[2, 2] * u
        g = geodetic(px, py, pz, _BOWRING_ITERATIONS)
        lat[i], lon[i], h[i] = g[0], g[1], g[2]
        C_en_into(lat[i], lon[i], Ce)
        # R = C_en(point) C_en0^T takes surface-ENU vectors to local-ENU
        for a in range(3):
            for b in range(3):
                R[a, b] = Ce[a, 0] * C_en0[b, 0] + Ce[a, 1] * C_en0[b, 1] + Ce[a, 2] * C_en0[b, 2]
        ve0, vn0, vu0 = md_rate[i] * t_nev[i, 1], md_rate[i] * t_nev[i, 0], -md_rate[i] * t_nev[i, 2]
        for a in range(3):
            v_n[i, a] = R[a, 0] * ve0 + R[a, 1] * vn0 + R[a, 2] * vu0
            for b in range(3):
                Cb[a, b] = R[a, 0] * Cb0[0, b] + R[a, 1] * Cb0[1, b] + R[a, 2] * Cb0[2, b]
        quat_from_C3(Cb, q[i])
