"""Compiled (numba) kernels behind the vectorised hot paths.

Scalar-loop versions of operations the package also offers in plain numpy
(:mod:`mwd.attitude`, :mod:`mwd.survey`, :mod:`mwd.earth`); the tests check
that both agree. Nothing here is public API. Conventions as in
:mod:`mwd.attitude`: Hamilton quaternions, scalar first, ``C_bn`` body to ENU.
"""

import math

import numpy as np
from numba import njit, prange

from .earth import A as _A, B as _B, E2 as _E2, F as _F

_EP2 = _E2 / (1.0 - _E2)


@njit(cache=True, inline="always")
def quat_from_C3(C, out):
    """Shepperd's method for one 3x3 DCM into ``out`` (4,), non-negative scalar part."""
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    if tr >= C[0, 0] and tr >= C[1, 1] and tr >= C[2, 2]:
        s = math.sqrt(max(1.0 + tr, 0.0)) * 2.0
        w, x, y, z = 0.25 * s, (C[2, 1] - C[1, 2]) / s, (C[0, 2] - C[2, 0]) / s, (C[1, 0] - C[0, 1]) / s
    elif C[0, 0] >= C[1, 1] and C[0, 0] >= C[2, 2]:
        s = math.sqrt(max(1.0 + 2.0 * C[0, 0] - tr, 0.0)) * 2.0
        w, x, y, z = (C[2, 1] - C[1, 2]) / s, 0.25 * s, (C[0, 1] + C[1, 0]) / s, (C[0, 2] + C[2, 0]) / s
    elif C[1, 1] >= C[2, 2]:
        s = math.sqrt(max(1.0 + 2.0 * C[1, 1] - tr, 0.0)) * 2.0
        w, x, y, z = (C[0, 2] - C[2, 0]) / s, (C[0, 1] + C[1, 0]) / s, 0.25 * s, (C[1, 2] + C[2, 1]) / s
    else:
        s = math.sqrt(max(1.0 + 2.0 * C[2, 2] - tr, 0.0)) * 2.0
        w, x, y, z = (C[1, 0] - C[0, 1]) / s, (C[0, 2] + C[2, 0]) / s, (C[1, 2] + C[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    out[0], out[1], out[2], out[3] = w / n, x / n, y / n, z / n


@njit(cache=True)
def quat_from_C_batch(C):
    """Quaternions ``(n, 4)`` from DCMs ``(n, 3, 3)``."""
    n = C.shape[0]
    q = np.empty((n, 4))
    for i in range(n):
        quat_from_C3(C[i], q[i])
    return q


@njit(cache=True, inline="always")
def _sin_ratio(lam, beta):
    if beta < 1e-4:
        return lam * (1.0 + (1.0 - lam * lam) * beta * beta / 6.0)
    return math.sin(lam * beta) / math.sin(beta)


@njit(cache=True, inline="always")
def _ratio_factor(b):
    b2 = b * b
    if b < 0.02:
        return 1.0 + b2 / 12.0 * (1.0 + b2 / 10.0 * (1.0 + 17.0 * b2 / 168.0 * (1.0 + 31.0 * b2 / 306.0)))
    return 2.0 / b * math.tan(0.5 * b)


@njit(cache=True, parallel=True)
def arc_eval(s, k, md, t_st, beta, pos_st, azi_st):
    """Minimum-curvature arc state at depths ``s`` on courses ``k`` (thesis eqs. 3.12-3.13).

    Parameters: ``s`` (n,) depths; ``k`` (n,) course index (station above);
    ``md`` (m,) station depths; ``t_st`` (m, 3) station tangents (NEV);
    ``beta`` (m-1,) course doglegs; ``pos_st`` (m, 3) station positions;
    ``azi_st`` (m,) station azimuths (used where the tangent is vertical).

    Returns ``t`` (n, 3), ``dt/ds`` (n, 3), ``pos`` (n, 3), ``inc`` (n,), ``azi`` (n,).
    """
    n = s.size
    t = np.empty((n, 3))
    dt = np.empty((n, 3))
    pos = np.empty((n, 3))
    inc = np.empty(n)
    azi = np.empty(n)
    two_pi = 2.0 * math.pi
    for i in prange(n):  # samples are independent
        j = k[i]
        d = md[j + 1] - md[j]
        lam = (s[i] - md[j]) / d
        b = beta[j]
        c1 = _sin_ratio(1.0 - lam, b)
        c2 = _sin_ratio(lam, b)
        kb = 1.0 if b < 1e-8 else b / math.sin(b)
        e1 = math.cos((1.0 - lam) * b)
        e2 = math.cos(lam * b)
        nrm = 0.0
        for a in range(3):
            t[i, a] = c1 * t_st[j, a] + c2 * t_st[j + 1, a]
            nrm += t[i, a] * t[i, a]
        nrm = math.sqrt(nrm)
        step = 0.5 * lam * d * _ratio_factor(lam * b)
        for a in range(3):
            t[i, a] /= nrm
            dt[i, a] = kb / d * (e2 * t_st[j + 1, a] - e1 * t_st[j, a])
            pos[i, a] = pos_st[j, a] + step * (t_st[j, a] + t[i, a])
        horiz = math.hypot(t[i, 0], t[i, 1])
        inc[i] = math.atan2(horiz, t[i, 2])
        if horiz < 1e-12:
            azi[i] = azi_st[j]
        else:
            azi[i] = math.atan2(t[i, 1], t[i, 0]) % two_pi
        if s[i] == md[j]:  # exactly on a station: the station itself
            for a in range(3):
                pos[i, a] = pos_st[j, a]
        elif s[i] == md[j + 1]:
            for a in range(3):
                pos[i, a] = pos_st[j + 1, a]
    return t, dt, pos, inc, azi


@njit(cache=True, parallel=True)
def reference_kernel(t_nev, pos_nev, inc, azi, tf, md_rate, lat0, lon0, h0, r0, C_en0):
    """Geodetic position, local-ENU velocity and attitude quaternion for each sample.

    ``t_nev``/``pos_nev`` are the path tangent and position in the tangent
    plane at the surface (NEV), ``inc, azi, tf`` the plan's angles, ``r0``
    the surface location in ECEF and ``C_en0`` its ECEF-to-ENU DCM.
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


#: samples per task of the parallel per-sample kernels
_CHUNK = 16384


@njit(cache=True)
def _reference_chunk(i0, i1, t_nev, pos_nev, inc, azi, tf, md_rate, r0, C_en0, lat, lon, h, v_n, q):
    Cb0 = np.empty((3, 3))
    R = np.empty((3, 3))
    Cb = np.empty((3, 3))
    Ce = np.empty((3, 3))
    for i in range(i0, i1):
        si, ci = math.sin(inc[i]), math.cos(inc[i])
        sa, ca = math.sin(azi[i]), math.cos(azi[i])
        st, ct = math.sin(tf[i]), math.cos(tf[i])
        # borehole frame in NEV: t, h (high side), r (right side)
        hN, hE, hV = ci * ca, ci * sa, -si
        rN, rE, rV = -sa, ca, 0.0
        tN, tE, tV = si * ca, si * sa, ci
        xN, xE, xV = ct * rN - st * hN, ct * rE - st * hE, ct * rV - st * hV
        zN, zE, zV = ct * hN + st * rN, ct * hE + st * rE, ct * hV + st * rV
        # columns x, y=t, z in ENU of the surface tangent frame
        Cb0[0, 0], Cb0[1, 0], Cb0[2, 0] = xE, xN, -xV
        Cb0[0, 1], Cb0[1, 1], Cb0[2, 1] = tE, tN, -tV
        Cb0[0, 2], Cb0[1, 2], Cb0[2, 2] = zE, zN, -zV
        # position: tangent-plane ENU -> ECEF -> geodetic (Bowring)
        e, nn, u = pos_nev[i, 1], pos_nev[i, 0], -pos_nev[i, 2]
        x = r0[0] + C_en0[0, 0] * e + C_en0[1, 0] * nn + C_en0[2, 0] * u
        y = r0[1] + C_en0[0, 1] * e + C_en0[1, 1] * nn + C_en0[2, 1] * u
        z = r0[2] + C_en0[0, 2] * e + C_en0[1, 2] * nn + C_en0[2, 2] * u
        lo = math.atan2(y, x)
        p = math.hypot(x, y)
        beta = math.atan2(z * _A, p * _B)
        la = 0.0
        for _ in range(2):  # two Bowring iterations: < 1e-13 rad within 10 km of the surface
            la = math.atan2(z + _EP2 * _B * math.sin(beta) ** 3, p - _E2 * _A * math.cos(beta) ** 3)
            beta = math.atan2((1.0 - _F) * math.sin(la), math.cos(la))
        sl, cl = math.sin(la), math.cos(la)
        lat[i], lon[i] = la, lo
        h[i] = p * cl + z * sl - _A * math.sqrt(1.0 - _E2 * sl * sl)
        so, co = math.sin(lo), math.cos(lo)
        Ce[0, 0], Ce[0, 1], Ce[0, 2] = -so, co, 0.0
        Ce[1, 0], Ce[1, 1], Ce[1, 2] = -sl * co, -sl * so, cl
        Ce[2, 0], Ce[2, 1], Ce[2, 2] = cl * co, cl * so, sl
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


# --------------------------------------------------------------------------
# strapdown: the discrete local-level mechanization and its exact inverse
# --------------------------------------------------------------------------

from .earth import GAMMA_E as _GE, K_SOMIGLIANA as _K, M_RATIO as _M, OMEGA_IE as _W  # noqa: E402


@njit(cache=True, inline="always")
def gravity(lat, h):
    """WGS-84 normal gravity magnitude (TR8350.2 eqs. 4-1 and 4-3)."""
    s2 = math.sin(lat) ** 2
    g = _GE * (1.0 + _K * s2) / math.sqrt(1.0 - _E2 * s2)
    return g * (1.0 - 2.0 / _A * (1.0 + _F + _M - 2.0 * _F * s2) * h + 3.0 * h * h / (_A * _A))


@njit(cache=True, inline="always")
def radii(lat):
    w = 1.0 - _E2 * math.sin(lat) ** 2
    return _A * (1.0 - _E2) / (w * math.sqrt(w)), _A / math.sqrt(w)


@njit(cache=True, inline="always")
def nav_rates(lat, h, ve, vn, out_ie, out_en):
    """Earth rate and transport rate in ENU at a state (Noureldin et al. 2013 eqs. 5.2, 5.8)."""
    RM, RN = radii(lat)
    out_ie[0], out_ie[1], out_ie[2] = 0.0, _W * math.cos(lat), _W * math.sin(lat)
    out_en[0] = -vn / (RM + h)
    out_en[1] = ve / (RN + h)
    out_en[2] = ve * math.tan(lat) / (RN + h)


@njit(cache=True, inline="always")
def qmul(p, q, out):
    w = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    x = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    y = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    z = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    out[0], out[1], out[2], out[3] = w, x, y, z


@njit(cache=True, inline="always")
def q_rotvec(x, y, z, out):
    a = math.sqrt(x * x + y * y + z * z)
    if a < 1e-4:
        k = 0.5 - a * a / 48.0
        c = 1.0 - a * a / 8.0 + a ** 4 / 384.0
    else:
        k = math.sin(0.5 * a) / a
        c = math.cos(0.5 * a)
    out[0], out[1], out[2], out[3] = c, k * x, k * y, k * z


@njit(cache=True, inline="always")
def dcm(q, C):
    w, x, y, z = q[0], q[1], q[2], q[3]
    C[0, 0], C[0, 1], C[0, 2] = w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)
    C[1, 0], C[1, 1], C[1, 2] = 2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)
    C[2, 0], C[2, 1], C[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z


@njit(cache=True, inline="always")
def solve_I_plus_skew(w0, w1, w2, b0, b1, b2, out):
    """Solve ``(I + [w x]) x = b`` exactly: ``x = (b - w x b + (w.b) w) / (1 + |w|^2)``."""
    c0 = w1 * b2 - w2 * b1
    c1 = w2 * b0 - w0 * b2
    c2 = w0 * b1 - w1 * b0
    d = w0 * b0 + w1 * b1 + w2 * b2
    n = 1.0 + w0 * w0 + w1 * w1 + w2 * w2
    out[0] = (b0 - c0 + d * w0) / n
    out[1] = (b1 - c1 + d * w1) / n
    out[2] = (b2 - c2 + d * w2) / n


@njit(cache=True, inline="always")
def mech_step(q, v, pos, dth, dv, pdth, pdv, dt, wie, wen, qa, qb, C):
    """One step of the local-level (ENU) mechanization, in place on ``q`` (4,), ``v`` (3,), ``pos`` (lat, lon, h).

    ``dth``, ``dv``: this step's body increments (rad, m/s); ``pdth``,
    ``pdv``: the previous step's (for the coning and sculling terms).
    ``wie``, ``wen``, ``qa``, ``qb``, ``C``: scratch arrays.
    """
    lat, h = pos[0], pos[2]
    sl, cl = math.sin(lat), math.cos(lat)
    w = 1.0 - _E2 * sl * sl
    RN = _A / math.sqrt(w)
    RM = RN * (1.0 - _E2) / w
    # Earth rate and transport rate at the start of the step (eqs. 3.18-3.19)
    wie0, wie1, wie2 = 0.0, _W * cl, _W * sl
    wen0 = -v[1] / (RM + h)
    wen1 = v[0] / (RN + h)
    wen2 = v[0] * sl / (cl * (RN + h))
    z0 = (wie0 + wen0) * dt
    z1 = (wie1 + wen1) * dt
    z2 = (wie2 + wen2) * dt
    dcm(q, C)
    # velocity: sculling (Savage 1998 two-sample form) and rotation compensation
    s0 = dv[0] + 0.5 * (dth[1] * dv[2] - dth[2] * dv[1]) + (pdth[1] * dv[2] - pdth[2] * dv[1]
                                                          + pdv[1] * dth[2] - pdv[2] * dth[1]) / 12.0
    s1 = dv[1] + 0.5 * (dth[2] * dv[0] - dth[0] * dv[2]) + (pdth[2] * dv[0] - pdth[0] * dv[2]
                                                          + pdv[2] * dth[0] - pdv[0] * dth[2]) / 12.0
    s2 = dv[2] + 0.5 * (dth[0] * dv[1] - dth[1] * dv[0]) + (pdth[0] * dv[1] - pdth[1] * dv[0]
                                                          + pdv[0] * dth[1] - pdv[1] * dth[0]) / 12.0
    cn0 = C[0, 0] * dv[0] + C[0, 1] * dv[1] + C[0, 2] * dv[2]
    cn1 = C[1, 0] * dv[0] + C[1, 1] * dv[1] + C[1, 2] * dv[2]
    cn2 = C[2, 0] * dv[0] + C[2, 1] * dv[1] + C[2, 2] * dv[2]
    f0 = C[0, 0] * s0 + C[0, 1] * s1 + C[0, 2] * s2 - 0.5 * (z1 * cn2 - z2 * cn1)
    f1 = C[1, 0] * s0 + C[1, 1] * s1 + C[1, 2] * s2 - 0.5 * (z2 * cn0 - z0 * cn2)
    f2 = C[2, 0] * s0 + C[2, 1] * s1 + C[2, 2] * s2 - 0.5 * (z0 * cn1 - z1 * cn0)
    # Coriolis and WGS-84 normal gravity at the start of the step
    w0, w1, w2 = 2 * wie0 + wen0, 2 * wie1 + wen1, 2 * wie2 + wen2
    g = _GE * (1.0 + _K * sl * sl) / math.sqrt(w)
    g = g * (1.0 - 2.0 / _A * (1.0 + _F + _M - 2.0 * _F * sl * sl) * h + 3.0 * h * h / (_A * _A))
    ve0, vn0, vu0 = v[0], v[1], v[2]
    v[0] = ve0 + f0 - (w1 * vu0 - w2 * vn0) * dt
    v[1] = vn0 + f1 - (w2 * ve0 - w0 * vu0) * dt
    v[2] = vu0 + f2 - (w0 * vn0 - w1 * ve0) * dt - g * dt
    # attitude: q_k = q(-zeta) * q_{k-1} * q(phi), phi with the coning correction
    p0 = dth[0] + (pdth[1] * dth[2] - pdth[2] * dth[1]) / 12.0
    p1 = dth[1] + (pdth[2] * dth[0] - pdth[0] * dth[2]) / 12.0
    p2 = dth[2] + (pdth[0] * dth[1] - pdth[1] * dth[0]) / 12.0
    q_rotvec(p0, p1, p2, qa)
    qmul(q, qa, qb)
    q_rotvec(-z0, -z1, -z2, qa)
    qmul(qa, qb, q)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for a in range(4):
        q[a] /= n
    # position: trapezoidal velocity; radii at the start (they change by ~1e-16
    # per step), cos(lat) and height at the mid-point
    me, mn, mu = 0.5 * (ve0 + v[0]), 0.5 * (vn0 + v[1]), 0.5 * (vu0 + v[2])
    h_mid = h + 0.5 * mu * dt
    dlat = mn * dt / (RM + h_mid)
    cl_mid = cl - 0.5 * sl * dlat
    pos[0] = lat + dlat
    pos[1] = pos[1] + me * dt / ((RN + h_mid) * cl_mid)
    pos[2] = h + mu * dt


@njit(cache=True)
def inverse_mechanization(lat, lon, h, v_n, q_bn, dt):
    """Body increments ``dtheta``, ``dv`` (n-1, 3) that make :func:`mech_step` reproduce the reference.

    Step k (from sample k-1 to k) inverts the forward step exactly: the
    rotation vector from ``q_{k-1}^* q(zeta) q_k``, the coning term solved as
    a linear equation in ``dtheta_k``; the specific-force increment from the
    velocity change less Coriolis and gravity, the rotation and sculling
    terms solved as a linear equation in ``dv_k``.
    """
    n = lat.size
    dth = np.zeros((n - 1, 3))
    dvb = np.zeros((n - 1, 3))
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    qc = np.empty(4)
    C = np.empty((3, 3))
    sol = np.empty(3)
    pth0, pth1, pth2 = 0.0, 0.0, 0.0
    pv0, pv1, pv2 = 0.0, 0.0, 0.0
    for k in range(1, n):
        la, hh = lat[k - 1], h[k - 1]
        ve, vn, vu = v_n[k - 1, 0], v_n[k - 1, 1], v_n[k - 1, 2]
        nav_rates(la, hh, ve, vn, wie, wen)
        z0 = (wie[0] + wen[0]) * dt
        z1 = (wie[1] + wen[1]) * dt
        z2 = (wie[2] + wen[2]) * dt
        # q(phi) = conj(q_{k-1}) * q(zeta) * q_k
        q_rotvec(z0, z1, z2, qa)
        qmul(qa, q_bn[k], qb)
        qc[0], qc[1], qc[2], qc[3] = q_bn[k - 1, 0], -q_bn[k - 1, 1], -q_bn[k - 1, 2], -q_bn[k - 1, 3]
        qmul(qc, qb, qa)
        if qa[0] < 0.0:
            for a in range(4):
                qa[a] = -qa[a]
        sv = math.sqrt(qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3])
        ang = 2.0 * math.atan2(sv, qa[0])
        kk = 2.0 / qa[0] * (1.0 + sv * sv / (3.0 * qa[0] * qa[0])) if sv < 1e-6 else ang / sv
        ph0, ph1, ph2 = kk * qa[1], kk * qa[2], kk * qa[3]
        # (I + [pdth/12 x]) dtheta = phi
        solve_I_plus_skew(pth0 / 12.0, pth1 / 12.0, pth2 / 12.0, ph0, ph1, ph2, sol)
        t0, t1, t2 = sol[0], sol[1], sol[2]
        # specific-force increment in the navigation frame
        w0, w1, w2 = 2 * wie[0] + wen[0], 2 * wie[1] + wen[1], 2 * wie[2] + wen[2]
        g = gravity(la, hh)
        f0 = v_n[k, 0] - ve + (w1 * vu - w2 * vn) * dt
        f1 = v_n[k, 1] - vn + (w2 * ve - w0 * vu) * dt
        f2 = v_n[k, 2] - vu + (w0 * vn - w1 * ve) * dt + g * dt
        dcm(q_bn[k - 1], C)
        cz0 = C[0, 0] * z0 + C[1, 0] * z1 + C[2, 0] * z2
        cz1 = C[0, 1] * z0 + C[1, 1] * z1 + C[2, 1] * z2
        cz2 = C[0, 2] * z0 + C[1, 2] * z1 + C[2, 2] * z2
        b0 = C[0, 0] * f0 + C[1, 0] * f1 + C[2, 0] * f2
        b1 = C[0, 1] * f0 + C[1, 1] * f1 + C[2, 1] * f2
        b2 = C[0, 2] * f0 + C[1, 2] * f1 + C[2, 2] * f2
        # minus (1/12) dv_{k-1} x dtheta_k
        b0 -= (pv1 * t2 - pv2 * t1) / 12.0
        b1 -= (pv2 * t0 - pv0 * t2) / 12.0
        b2 -= (pv0 * t1 - pv1 * t0) / 12.0
        solve_I_plus_skew(0.5 * t0 + pth0 / 12.0 - 0.5 * cz0, 0.5 * t1 + pth1 / 12.0 - 0.5 * cz1,
                          0.5 * t2 + pth2 / 12.0 - 0.5 * cz2, b0, b1, b2, sol)
        dth[k - 1, 0], dth[k - 1, 1], dth[k - 1, 2] = t0, t1, t2
        dvb[k - 1, 0], dvb[k - 1, 1], dvb[k - 1, 2] = sol[0], sol[1], sol[2]
        pth0, pth1, pth2 = t0, t1, t2
        pv0, pv1, pv2 = sol[0], sol[1], sol[2]
    return dth, dvb


@njit(cache=True)
def mechanize(q0, v0, pos0, dtheta, dv, dt, pdth0, pdv0, h_ref, hold_height, out_every):
    """Run :func:`mech_step` over all increments from one initial state.

    Returns the history every ``out_every`` steps (including the initial
    state): ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3) as lat, lon, h. With
    ``hold_height`` the height is reset to ``h_ref[k]`` after each step.
    """
    n = dtheta.shape[0]
    m = n // out_every + 1
    Q = np.empty((m, 4))
    V = np.empty((m, 3))
    P = np.empty((m, 3))
    q = q0.copy()
    v = v0.copy()
    pos = pos0.copy()
    pdth = pdth0.copy()
    pdv = pdv0.copy()
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    C = np.empty((3, 3))
    Q[0], V[0], P[0] = q, v, pos
    j = 1
    for k in range(n):
        mech_step(q, v, pos, dtheta[k], dv[k], pdth, pdv, dt, wie, wen, qa, qb, C)
        if hold_height:
            pos[2] = h_ref[k + 1]
        pdth[:] = dtheta[k]
        pdv[:] = dv[k]
        if (k + 1) % out_every == 0:
            Q[j], V[j], P[j] = q, v, pos
            j += 1
    return Q[:j], V[:j], P[:j]


@njit(cache=True, inline="always")
def _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate state ``i`` of a batch over all increments, in place (biases removed first)."""
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    C = np.empty((3, 3))
    cth = np.empty(3)
    cdv = np.empty(3)
    qi, vi, pi, pth, pv = q[i], v[i], pos[i], pdth[i], pdv[i]
    for k in range(dtheta.shape[0]):
        for a in range(3):
            cth[a] = dtheta[k, a] - bg[i, a] * dt
            cdv[a] = dv[k, a] - ba[i, a] * dt
        mech_step(qi, vi, pi, cth, cdv, pth, pv, dt, wie, wen, qa, qb, C)
        for a in range(3):
            pth[a] = cth[a]
            pv[a] = cdv[a]


@njit(cache=True, parallel=True)
def propagate_batch(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate m states together over a block of increments, in place, one thread per share of states.

    ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3), ``pdth``/``pdv`` (m, 3) the
    previous corrected increments of each state; ``dtheta``/``dv`` (K, 3)
    the measured increments; ``bg``/``ba`` (m, 3) each state's gyro and
    accelerometer bias (rad/s, m/s^2), removed before the step. Memory use is
    independent of K: only the final states are kept.
    """
    for i in prange(q.shape[0]):
        _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)


@njit(cache=True)
def propagate_batch_serial(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """:func:`propagate_batch` on one thread: for the short blocks of a filter cycle, where starting
    threads costs more than the work."""
    for i in range(q.shape[0]):
        _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)


# --------------------------------------------------------------------------
# filter helpers: the [+] and [-] of the navigation state, batched
# --------------------------------------------------------------------------

@njit(cache=True)
def boxplus_kernel(q0, v0, pos0, bg0, ba0, d):
    """``x0 [+] d_i`` for error vectors ``d`` (m, 15); see :mod:`mwd.filters`."""
    m = d.shape[0]
    q = np.empty((m, 4))
    v = np.empty((m, 3))
    pos = np.empty((m, 3))
    bg = np.empty((m, 3))
    ba = np.empty((m, 3))
    lat, lon, h = pos0[0], pos0[1], pos0[2]
    RM, RN = radii(lat)
    cl = math.cos(lat)
    qa = np.empty(4)
    for i in range(m):
        pos[i, 0] = lat + d[i, 1] / (RM + h)
        pos[i, 1] = lon + d[i, 0] / ((RN + h) * cl)
        pos[i, 2] = h + d[i, 2]
        for a in range(3):
            v[i, a] = v0[a] + d[i, 3 + a]
            bg[i, a] = bg0[a] + d[i, 9 + a]
            ba[i, a] = ba0[a] + d[i, 12 + a]
        q_rotvec(d[i, 6], d[i, 7], d[i, 8], qa)
        qmul(qa, q0, q[i])
    return q, v, pos, bg, ba


@njit(cache=True)
def boxminus_kernel(q, v, pos, bg, ba, q0, v0, pos0, bg0, ba0):
    """``X_i [-] x0`` (m, 15)."""
    m = q.shape[0]
    d = np.empty((m, 15))
    lat, lon, h = pos0[0], pos0[1], pos0[2]
    RM, RN = radii(lat)
    cl = math.cos(lat)
    qc = np.empty(4)
    qc[0], qc[1], qc[2], qc[3] = q0[0], -q0[1], -q0[2], -q0[3]
    dq = np.empty(4)
    for i in range(m):
        d[i, 0] = (pos[i, 1] - lon) * (RN + h) * cl
        d[i, 1] = (pos[i, 0] - lat) * (RM + h)
        d[i, 2] = pos[i, 2] - h
        for a in range(3):
            d[i, 3 + a] = v[i, a] - v0[a]
            d[i, 9 + a] = bg[i, a] - bg0[a]
            d[i, 12 + a] = ba[i, a] - ba0[a]
        qmul(q[i], qc, dq)
        if dq[0] < 0.0:
            for a in range(4):
                dq[a] = -dq[a]
        s = math.sqrt(dq[1] * dq[1] + dq[2] * dq[2] + dq[3] * dq[3])
        k = 2.0 / dq[0] if s < 1e-12 else 2.0 * math.atan2(s, dq[0]) / s
        d[i, 6], d[i, 7], d[i, 8] = k * dq[1], k * dq[2], k * dq[3]
    return d


@njit(cache=True)
def dcm_batch(q):
    m = q.shape[0]
    C = np.empty((m, 3, 3))
    for i in range(m):
        dcm(q[i], C[i])
    return C


@njit(cache=True, inline="always")
def local_nev(lat, lon, h, r0, Cen, out):
    """North, East, TVD (m) into ``out`` of one geodetic position about an origin with ECEF position
    ``r0`` and ECEF-to-ENU rotation ``Cen`` (:func:`mwd.earth.local_from_geodetic`)."""
    _, RN = radii(lat)
    cl = math.cos(lat)
    x = (RN + h) * cl * math.cos(lon) - r0[0]
    y = (RN + h) * cl * math.sin(lon) - r0[1]
    z = ((1.0 - _E2) * RN + h) * math.sin(lat) - r0[2]
    out[0] = Cen[1, 0] * x + Cen[1, 1] * y + Cen[1, 2] * z
    out[1] = Cen[0, 0] * x + Cen[0, 1] * y + Cen[0, 2] * z
    out[2] = -(Cen[2, 0] * x + Cen[2, 1] * y + Cen[2, 2] * z)


@njit(cache=True)
def local_nev_batch(pos, r0, Cen):
    """:func:`local_nev` of positions ``pos`` (m, 3) (latitude, longitude, height)."""
    m = pos.shape[0]
    out = np.empty((m, 3))
    for i in range(m):
        local_nev(pos[i, 0], pos[i, 1], pos[i, 2], r0, Cen, out[i])
    return out


@njit(cache=True)
def nav_to_body(q, x):
    """``C_nb x_i`` for attitudes ``q`` (n, 4) and navigation-frame vectors ``x`` (n, 3)."""
    n = q.shape[0]
    out = np.empty((n, 3))
    C = np.empty((3, 3))
    for i in range(n):
        dcm(q[i], C)
        for a in range(3):
            out[i, a] = C[0, a] * x[i, 0] + C[1, a] * x[i, 1] + C[2, a] * x[i, 2]
    return out


@njit(cache=True, inline="always")
def tool_angles(q, C):
    """Inclination, azimuth and gravity toolface of one attitude ``q`` (``C`` is scratch), rules of
    :mod:`mwd.attitude`."""
    dcm(q, C)
    # NEV components of the body axes: N = row 1 (ENU), E = row 0, V = -row 2
    tN, tE, tV = C[1, 1], C[0, 1], -C[2, 1]
    zN, zE, zV = C[1, 2], C[0, 2], -C[2, 2]
    xN, xE, xV = C[1, 0], C[0, 0], -C[2, 0]
    horiz = math.hypot(tN, tE)
    inc = math.atan2(horiz, tV)
    a = 0.0 if horiz < 1e-12 else math.atan2(tE, tN)
    ci, si, ca, sa = math.cos(inc), math.sin(inc), math.cos(a), math.sin(a)
    hN, hE, hV = ci * ca, ci * sa, -si
    rN, rE = -sa, ca
    num = (zN * rN + zE * rE) - (xN * hN + xE * hE + xV * hV)
    den = (zN * hN + zE * hE + zV * hV) + (xN * rN + xE * rE)
    two_pi = 2.0 * math.pi
    return inc, a % two_pi, math.atan2(num, den) % two_pi


@njit(cache=True)
def tool_angles_batch(q):
    """Inclination, azimuth and gravity toolface of states ``q`` (m, 4), rules of :mod:`mwd.attitude`."""
    m = q.shape[0]
    inc = np.empty(m)
    azi = np.empty(m)
    tf = np.empty(m)
    C = np.empty((3, 3))
    for i in range(m):
        inc[i], azi[i], tf[i] = tool_angles(q[i], C)
    return inc, azi, tf


# --------------------------------------------------------------------------
# sensor errors: one pass over the samples of a triad
# --------------------------------------------------------------------------

@njit(cache=True, parallel=True)
def triad_compose(u, f, T, Tdot, V, s, a, M, b0, temp, t_signs, g_sens, vib_bias, v_signs, extra, noise,
                  noise_scale, vib_noise, limit, dt):
    """Measured increments of one triad from its mean rates ``u`` (n, 3) (see :mod:`mwd.sensors`).

    Per sample: scale factor with asymmetry, misalignment ``M u``, biases
    (constant, temperature ``(temp . [T, T^2, dT/dt]) * t_signs``,
    g-sensitivity ``g_sens f``, vibration ``vib_bias V v_signs``, and the
    precomputed ``extra`` (n, 3) or (0, 3)), white noise ``noise_scale (1 +
    vib_noise V) noise`` (``noise`` (n, 3) or (0, 3)), clipping at
    ``limit``, times ``dt``.
    """
    n = u.shape[0]
    out = np.empty((n, 3))
    has_extra = extra.shape[0] == n
    has_noise = noise.shape[0] == n
    for i in prange(n):
        tb = temp[0] * T[i] + temp[1] * T[i] * T[i] + temp[2] * Tdot[i]
        sc = noise_scale * (1.0 + vib_noise * V[i])
        for c in range(3):
            x = u[i, c]
            sg = 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
            y = x * (1.0 + s[c] + a[c] * sg)
            y += M[c, 0] * u[i, 0] + M[c, 1] * u[i, 1] + M[c, 2] * u[i, 2]
            y += b0[c] + tb * t_signs[c] + g_sens * f[i, c] + vib_bias * V[i] * v_signs[c]
            if has_extra:
                y += extra[i, c]
            if has_noise:
                y += sc * noise[i, c]
            if y > limit:
                y = limit
            elif y < -limit:
                y = -limit
            out[i, c] = y * dt
    return out
