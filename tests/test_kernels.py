"""Every compiled kernel of mwd._kernels against its NumPy reference, on random inputs.

After pyins' ``tests/test_numba_integrate.py``, which compares its compiled
``gravity(lat, alt)`` with ``earth.gravity(lat, alt)``. The reference is the
package's NumPy function where one exists; otherwise a plain NumPy version
written here from the equations in the kernel's docstring, or scipy's
``scipy.spatial.transform.Rotation`` for quaternions and DCMs (Hamilton
product = composition ``r1 * r2``, ``as_matrix`` = ``C(q)``).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mwd import attitude, earth, survey, units
from mwd._kernels import attitude as katt
from mwd._kernels import earth as kearth
from mwd._kernels import filters as kfilt
from mwd._kernels import imu as kimu
from mwd._kernels import kinematics as kkin
from mwd._kernels import sensors as ksens
from mwd._kernels import strapdown as kstrap
from mwd._kernels import survey as ksurv
from mwd._kernels import units as kunits

N = 2000


@pytest.fixture
def rng():
    return np.random.default_rng(20240917)


def _positions(rng, n=N):
    """Random geodetic positions: latitudes within 85 deg, heights -10 km to +10 km."""
    return rng.uniform(-1.48, 1.48, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-1e4, 1e4, n)


def _quats(rng, n=N):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _scipy(q):
    return Rotation.from_quat(q, scalar_first=True)


def _same_rotation(q1, q2, atol):
    """Quaternions equal up to sign."""
    s = np.where(np.sum(q1 * q2, axis=-1) < 0.0, -1.0, 1.0)[..., None]
    np.testing.assert_allclose(q1, s * q2, rtol=0, atol=atol)


# --------------------------------------------------------------------------- units


def test_wrap_kernels_are_units_and_complex_angle(rng):
    a = np.concatenate([rng.uniform(-50, 50, N), [0.0, np.pi, -np.pi, 2 * np.pi, 3 * np.pi]])
    w = np.array([kunits.wrap_pi(x) for x in a])
    w2 = np.array([kunits.wrap_2pi(x) for x in a])
    np.testing.assert_array_equal(w, units.wrap_pi(a))
    np.testing.assert_array_equal(w2, units.wrap_2pi(a))
    # reference: the angle of exp(i a), and (-pi, pi] / [0, 2 pi) ranges
    np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * a), atol=1e-13)
    assert np.all((w > -np.pi) & (w <= np.pi)) and np.all((w2 >= 0) & (w2 < 2 * np.pi))
    assert kunits.wrap_pi(-np.pi) == np.pi


# --------------------------------------------------------------------------- earth


def test_gravity_radii_and_rates_are_earths(rng):
    lat, lon, h = _positions(rng)
    ve, vn = rng.normal(0, 50, N), rng.normal(0, 50, N)
    g = np.array([kearth.gravity(a, b) for a, b in zip(lat, h)])
    np.testing.assert_allclose(g, earth.normal_gravity(lat, h), rtol=1e-15)
    R = np.array([kearth.radii(a) for a in lat])
    np.testing.assert_allclose(R, np.column_stack(earth.radii_of_curvature(lat)), rtol=1e-15)
    wie, wen = np.empty((N, 3)), np.empty((N, 3))
    for i in range(N):
        kearth.nav_rates(lat[i], h[i], ve[i], vn[i], wie[i], wen[i])
    np.testing.assert_allclose(wie, earth.earth_rate_n(lat), rtol=1e-15, atol=0)
    v = np.column_stack([ve, vn, np.zeros(N)])
    np.testing.assert_allclose(wen, earth.transport_rate_n(lat, h, v), rtol=1e-14, atol=0)
    # and an outside value: Somigliana at 45 deg, TR8350.2 eq. 4-1 with table 3.4's constants
    s2 = np.sin(np.pi / 4) ** 2
    ge = 9.7803253359 * (1 + 0.00193185265241 * s2) / np.sqrt(1 - 6.69437999014e-3 * s2)
    assert kearth.gravity(np.pi / 4, 0.0) == pytest.approx(ge, rel=1e-12)


def test_ecef_geodetic_and_local_are_earths(rng):
    lat, lon, h = _positions(rng)
    r = np.array([kearth.ecef(*p) for p in zip(lat, lon, h)])
    np.testing.assert_allclose(r, earth.ecef_from_geodetic(lat, lon, h), rtol=1e-15, atol=1e-9)
    back = np.array([kearth.geodetic(x, y, z, 6) for x, y, z in r])
    np.testing.assert_allclose(back, np.column_stack(earth.geodetic_from_ecef(r)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(back[:, :2], np.column_stack([lat, lon]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(back[:, 2], h, rtol=0, atol=1e-8)
    # two iterations, as the reference kernel uses them: < 1e-13 rad within 10 km of the surface
    two = np.array([kearth.geodetic(x, y, z, 2) for x, y, z in r])
    np.testing.assert_allclose(two[:, :2], back[:, :2], rtol=0, atol=1e-13)
    C = np.empty((3, 3))
    for i in range(0, N, 97):
        kearth.C_en_into(lat[i], lon[i], C)
        np.testing.assert_array_equal(C, earth.C_en(lat[i], lon[i]))
    origin = earth.SurfaceLocation(lat[0], lon[0], h[0])
    near = (lat[0] + rng.normal(0, 1e-3, 300), lon[0] + rng.normal(0, 1e-3, 300), h[0] + rng.normal(0, 2e3, 300))
    r0 = earth.ecef_from_geodetic(origin.lat, origin.lon, origin.h)
    Cen = earth.C_en(origin.lat, origin.lon)
    out = np.empty((300, 3))
    for i in range(300):
        kearth.local_nev(near[0][i], near[1][i], near[2][i], r0, Cen, out[i])
    np.testing.assert_allclose(out, earth.local_from_geodetic(*near, origin), rtol=0, atol=1e-8)
    np.testing.assert_allclose(kfilt.local_nev_batch(np.column_stack(near), r0, Cen), out, rtol=0, atol=0)


# --------------------------------------------------------------------------- attitude


def test_quaternion_product_and_dcm_are_attitudes_and_scipys(rng):
    p, q = _quats(rng), _quats(rng)
    out = np.empty((N, 4))
    for i in range(N):
        katt.qmul(p[i], q[i], out[i])
    np.testing.assert_array_equal(out, attitude.quat_multiply(p, q))
    _same_rotation(out, (_scipy(p) * _scipy(q)).as_quat(scalar_first=True), 1e-15)
    C = kfilt.dcm_batch(q)
    np.testing.assert_array_equal(C, attitude.C_from_quat(q))
    np.testing.assert_allclose(C, _scipy(q).as_matrix(), rtol=0, atol=1e-15)
    one = np.empty((3, 3))
    katt.dcm(q[7], one)
    np.testing.assert_array_equal(one, C[7])


def test_rotation_vector_quaternion_is_attitudes_and_scipys(rng):
    axis = rng.normal(size=(N, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.concatenate([10 ** rng.uniform(-9, -4, N // 2), rng.uniform(1e-4, 3.0, N - N // 2)])
    phi = axis * angle[:, None]  # both sides of the 1e-4 rad series switch
    out = np.empty((N, 4))
    for i in range(N):
        katt.q_rotvec(*phi[i], out[i])
    np.testing.assert_allclose(out, attitude.quat_from_rotvec(phi), rtol=0, atol=2e-16)
    np.testing.assert_allclose(out, Rotation.from_rotvec(phi).as_quat(scalar_first=True, canonical=True),
                               rtol=0, atol=1e-15)


def test_shepperd_is_attitudes_and_scipys(rng):
    q = _quats(rng)
    C = _scipy(q).as_matrix()
    # the four branches: rotations by about pi about each axis make one diagonal entry the largest
    C[:4] = Rotation.from_rotvec(np.array([[0.1, 0.2, 0.05], [3.1, 0.1, 0], [0.1, 3.1, 0], [0, 0.1, 3.1]])).as_matrix()
    out = np.empty((N, 4))
    for i in range(N):
        katt.quat_from_C3(C[i], out[i])
    assert np.all(out[:, 0] >= 0)
    np.testing.assert_allclose(out, attitude.quat_from_C(C), rtol=0, atol=1e-16)
    _same_rotation(out, Rotation.from_matrix(C).as_quat(scalar_first=True), 1e-15)


def test_tool_angles_are_attitudes(rng):
    q = _quats(rng)
    # a vertical tool (body y down) at several toolfaces: the zero-inclination rule
    q[:8] = attitude.quat_from_inc_azi_tf(np.zeros(8), np.zeros(8), np.linspace(0, 6, 8))
    inc, azi, tf = kfilt.tool_angles_batch(q)
    i_ref, a_ref, t_ref = attitude.inc_azi_tf_from_quat(q)
    np.testing.assert_allclose(inc, i_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(units.wrap_pi(azi - a_ref), 0, atol=1e-12)
    np.testing.assert_allclose(units.wrap_pi(tf - t_ref), 0, atol=1e-12)
    assert np.all(azi[:8] == 0.0) and np.all((azi >= 0) & (azi < 2 * np.pi))
    one = kfilt.tool_angles(q[9], np.empty((3, 3)))
    assert one == (inc[9], azi[9], tf[9])


def test_nav_to_body_is_the_transposed_dcm(rng):
    q, x = _quats(rng), rng.normal(size=(N, 3))
    np.testing.assert_allclose(kimu.nav_to_body(q, x), np.einsum("nji,nj->ni", attitude.C_from_quat(q), x),
                               rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- survey


def test_ratio_factor_and_sin_ratio_against_their_formulas(rng):
    b = np.concatenate([10 ** rng.uniform(-8, np.log10(0.02), N // 2), rng.uniform(0.02, 3.0, N // 2), [0.0]])
    rf = np.array([ksurv.ratio_factor(x) for x in b])
    with np.errstate(divide="ignore", invalid="ignore"):
        ref = np.where(b > 1e-6, 2.0 / b * np.tan(0.5 * b), 1.0 + b * b / 12.0)
    np.testing.assert_allclose(rf, ref, rtol=2e-14)
    np.testing.assert_array_equal(ksurv.ratio_factor_ufunc(b), rf)
    np.testing.assert_array_equal(survey.ratio_factor(b), rf)
    lam = rng.uniform(0, 1, b.size)
    sr = np.array([ksurv.sin_ratio(a, x) for a, x in zip(lam, b)])
    with np.errstate(divide="ignore", invalid="ignore"):
        ref = np.where(b > 1e-8, np.sin(lam * b) / np.sin(b), lam)
    np.testing.assert_allclose(sr, ref, rtol=1e-13)


def test_dogleg_kernel_against_the_angle_between_directions(rng):
    # the dogleg is the angle between the two unit tangents (N, E, TVD); the arccos of their dot product
    # loses digits near 0 and pi, so compare with the arctan2 of cross and dot products
    i1, a1, i2, a2 = rng.uniform(0, np.pi, N), rng.uniform(0, 2 * np.pi, N), rng.uniform(0, np.pi, N), \
        rng.uniform(0, 2 * np.pi, N)
    t1, t2 = survey.direction_nev(i1, a1), survey.direction_nev(i2, a2)
    ref = np.arctan2(np.linalg.norm(np.cross(t1, t2), axis=1), np.sum(t1 * t2, axis=1))
    d = np.array([ksurv.dogleg(*x) for x in zip(i1, a1, i2, a2)])
    np.testing.assert_allclose(d, ref, rtol=0, atol=1e-7)  # asin(sqrt(.)) near pi: sqrt(eps) ~ 1.5e-8
    np.testing.assert_array_equal(ksurv.dogleg_ufunc(i1, a1, i2, a2), d)
    np.testing.assert_array_equal(survey.dogleg(i1, a1, i2, a2), d)
    assert ksurv.dogleg(0.3, 1.0, 0.3, 1.0) == 0.0


def test_arc_eval_against_eqs_3_12_and_3_13(rng):
    s = survey.Survey.from_degrees([0, 100, 250, 400, 700, 900], [0, 10, 35, 35.5, 80, 95], [0, 40, 45, 300, 310, 10])
    md = np.sort(rng.uniform(s.md[0], s.md[-1], N))
    t_st = survey.direction_nev(s.inc, s.azi)
    beta = survey.dogleg(s.inc[:-1], s.azi[:-1], s.inc[1:], s.azi[1:])
    pos_st = s.positions()
    k = np.clip(np.searchsorted(s.md, md, side="right") - 1, 0, s.md.size - 2)
    t, dt, pos, inc, azi = ksurv.arc_eval(md, k, s.md, t_st, beta, pos_st, s.azi)
    # plain NumPy: the slerp of the station tangents, its derivative, and the minimum-curvature step
    d = np.diff(s.md)[k]
    lam = ((md - s.md[k]) / d)[:, None]
    b = beta[k][:, None]
    t1, t2 = t_st[k], t_st[k + 1]
    t_ref = (np.sin((1 - lam) * b) * t1 + np.sin(lam * b) * t2) / np.sin(b)
    dt_ref = b / (d[:, None] * np.sin(b)) * (np.cos(lam * b) * t2 - np.cos((1 - lam) * b) * t1)
    x = (lam * b)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        rf = np.where(x > 1e-6, 2.0 / x * np.tan(0.5 * x), 1.0 + x * x / 12.0)
    pos_ref = pos_st[k] + (0.5 * lam[:, 0] * d * rf)[:, None] * (t1 + t_ref)
    np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dt, dt_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(pos, pos_ref, rtol=0, atol=1e-10)
    i_ref, a_ref = survey.inc_azi_from_direction(t_ref, s.azi[k])
    np.testing.assert_allclose(inc, i_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(units.wrap_pi(azi - a_ref), 0, atol=1e-12)
    # on the stations: the stations themselves
    _, _, p_st, _, _ = ksurv.arc_eval(s.md[:-1].copy(), np.arange(s.md.size - 1), s.md, t_st, beta, pos_st, s.azi)
    np.testing.assert_array_equal(p_st, pos_st[:-1])


# --------------------------------------------------------------------------- kinematics


def test_reference_kernel_against_geodetic_from_local(rng, site):
    s = survey.Survey.from_degrees([0, 300, 900, 2500], [0, 20, 60, 88], [10, 30, 80, 95], tie_on=(0, 0, 0))
    md = np.sort(rng.uniform(0, s.md[-1], N))
    t_nev, _ = s.tangent_and_curvature(md)
    inc, azi, pos, _ = s.at(md)
    tf = rng.uniform(0, 2 * np.pi, N)
    md_rate = rng.uniform(0, 0.3, N)
    r0 = earth.ecef_from_geodetic(site.lat, site.lon, site.h)
    C0 = earth.C_en(site.lat, site.lon)
    lat, lon, h, v_n, q = kkin.reference_kernel(t_nev, pos, inc, azi, tf, md_rate, site.lat, site.lon, site.h, r0, C0)
    lat_r, lon_r, h_r = earth.geodetic_from_local(pos, site)
    np.testing.assert_allclose(lat, lat_r, rtol=0, atol=1e-13)
    np.testing.assert_allclose(lon, lon_r, rtol=0, atol=1e-13)
    np.testing.assert_allclose(h, h_r, rtol=0, atol=1e-7)
    R = earth.C_en(lat_r, lon_r) @ C0.T
    np.testing.assert_allclose(v_n, np.einsum("nij,nj->ni", R, earth.enu_from_nev(md_rate[:, None] * t_nev)),
                               rtol=0, atol=1e-15)
    C_ref = R @ attitude.C_bn_from_inc_azi_tf(inc, azi, tf)
    np.testing.assert_allclose(attitude.C_from_quat(q), C_ref, rtol=0, atol=1e-14)
    _same_rotation(q, Rotation.from_matrix(C_ref).as_quat(scalar_first=True), 1e-14)


# --------------------------------------------------------------------------- strapdown


def _numpy_step(q, v, pos, dth, dv, pdth, pdv, dt):
    """One mechanization step in plain NumPy from the equations of the mwd.strapdown docstring."""
    lat, lon, h = pos
    R_M, R_N = earth.radii_of_curvature(lat)
    w_ie, w_en = earth.earth_rate_n(lat), earth.transport_rate_n(lat, h, v)
    zeta = (w_ie + w_en) * dt
    C = attitude.C_from_quat(q)
    f = C @ (dv + 0.5 * np.cross(dth, dv) + (np.cross(pdth, dv) + np.cross(pdv, dth)) / 12.0) \
        - 0.5 * np.cross(zeta, C @ dv)
    v1 = v + f - np.cross(2 * w_ie + w_en, v) * dt - np.array([0.0, 0.0, earth.normal_gravity(lat, h)]) * dt
    phi = dth + np.cross(pdth, dth) / 12.0
    q1 = attitude.quat_multiply(attitude.quat_from_rotvec(-zeta), attitude.quat_multiply(q, attitude.quat_from_rotvec(phi)))
    m = 0.5 * (v + v1)
    h_mid = h + 0.5 * m[2] * dt
    dlat = m[1] * dt / (R_M + h_mid)
    cl_mid = np.cos(lat) - 0.5 * np.sin(lat) * dlat
    return q1 / np.linalg.norm(q1), v1, np.array([lat + dlat, lon + m[0] * dt / ((R_N + h_mid) * cl_mid), h + m[2] * dt])


def _random_run(rng, n):
    dt = 0.01
    dtheta = rng.normal(0, 1e-3, (n, 3)) + np.array([0.0, 0.02, 0.0])  # string turning about 2 rad/s
    dv = rng.normal(0, 1e-3, (n, 3)) + np.array([0.0, -9.81 * dt * 0.5, 9.81 * dt * 0.8])
    q0 = attitude.quat_from_inc_azi_tf(0.7, 2.0, 0.3)
    return q0, np.array([0.1, -0.2, 0.05]), np.array([0.9, -2.0, 500.0]), dtheta, dv, dt


def test_mechanize_against_a_numpy_mechanization(rng):
    n = 300
    q0, v0, p0, dtheta, dv, dt = _random_run(rng, n)
    pdth0, pdv0 = rng.normal(0, 1e-3, 3), rng.normal(0, 1e-3, 3)
    Q, V, P = kstrap.mechanize(q0, v0, p0, dtheta, dv, dt, pdth0, pdv0, np.zeros(1), False, 1)
    q, v, p, pth, pv = q0, v0, p0, pdth0, pdv0
    for k in range(n):
        q, v, p = _numpy_step(q, v, p, dtheta[k], dv[k], pth, pv, dt)
        pth, pv = dtheta[k], dv[k]
        np.testing.assert_allclose(Q[k + 1], q, rtol=0, atol=1e-13)
        np.testing.assert_allclose(V[k + 1], v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(P[k + 1, :2], p[:2], rtol=0, atol=1e-15)
        np.testing.assert_allclose(P[k + 1, 2], p[2], rtol=0, atol=1e-10)
    # mech_step itself, one call
    qs, vs, ps = q0.copy(), v0.copy(), p0.copy()
    kstrap.mech_step(qs, vs, ps, dtheta[0], dv[0], pdth0, pdv0, dt, np.empty(3), np.empty(3), np.empty(4),
                     np.empty(4), np.empty((3, 3)))
    np.testing.assert_array_equal(np.concatenate([qs, vs, ps]), np.concatenate([Q[1], V[1], P[1]]))
    # history every 7 steps, and the height held
    Q7, _, P7 = kstrap.mechanize(q0, v0, p0, dtheta, dv, dt, pdth0, pdv0, np.full(n + 1, 123.0), True, 7)
    assert Q7.shape == (n // 7 + 1, 4) and np.all(P7[:, 2][1:] == 123.0)


def _sigma_all_chunks(q, *args):
    """kstrap.propagate_sigma over every chunk of the batch."""
    kstrap.propagate_sigma(q, *args, 0, -(-q.shape[0] // kstrap.LANES))


@pytest.mark.parametrize("kernel", [kstrap.propagate_batch_serial, _sigma_all_chunks])
def test_batch_propagation_against_the_numpy_mechanization(rng, kernel):
    K, m = 60, 5
    q0, v0, p0, dtheta, dv, dt = _random_run(rng, K)
    q = np.tile(q0, (m, 1)) + rng.normal(0, 1e-3, (m, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = v0 + rng.normal(0, 0.1, (m, 3))
    pos = p0 + rng.normal(0, 1e-5, (m, 3))
    pdth, pdv = rng.normal(0, 1e-3, (m, 3)), rng.normal(0, 1e-3, (m, 3))
    bg, ba = rng.normal(0, 1e-4, (m, 3)), rng.normal(0, 1e-2, (m, 3))
    start = [x.copy() for x in (q, v, pos, pdth, pdv)]
    kernel(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)
    for i in range(m):
        qi, vi, pi, pth, pv = (x[i] for x in start)
        for k in range(K):
            cth, cdv = dtheta[k] - bg[i] * dt, dv[k] - ba[i] * dt
            qi, vi, pi = _numpy_step(qi, vi, pi, cth, cdv, pth, pv, dt)
            pth, pv = cth, cdv
        np.testing.assert_allclose(q[i], qi, rtol=0, atol=1e-13)
        np.testing.assert_allclose(v[i], vi, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pos[i, :2], pi[:2], rtol=0, atol=1e-15)
        np.testing.assert_allclose(pdth[i], pth, rtol=0, atol=0)  # the last corrected increments are kept


def _sigma_batch(rng, m, K, dt=0.01):
    """A batch of ``m`` states near 51 deg N, each with its own biases, over ``K`` samples of a string that
    turns at 10 deg/s for the first half and stands still for the second (body rates below the
    rotation-vector series threshold of 1e-4 rad a step there), the accelerometers reading about 1 g."""
    q = rng.normal(size=(m, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(0, 0.05, (m, 3))
    pos = np.column_stack([np.radians(51.2) + rng.normal(0, 1e-6, m), np.radians(-114.0) + rng.normal(0, 1e-6, m),
                           1000.0 + rng.normal(0, 1.0, m)])
    pdth, pdv = rng.normal(0, 1e-4, (m, 3)), rng.normal(0, 1e-3, (m, 3))
    bg, ba = rng.normal(0, 1e-5, (m, 3)), rng.normal(0, 1e-3, (m, 3))
    dtheta = rng.normal(0, 1e-7, (K, 3))
    dtheta[: K // 2, 2] += np.radians(10.0) * dt
    dv = rng.normal(0, 1e-4, (K, 3)) + [0.0, 0.0, 9.81 * dt]
    return (q, v, pos, pdth, pdv), dtheta, dv, dt, bg, ba


@pytest.mark.parametrize("m", [1, 3, 8, 9, 31])
def test_sigma_kernel_gives_the_bits_of_the_per_state_kernel(rng, m):
    """The states-in-vector-lanes kernel against propagate_batch_serial, bit for bit: batches of odd and even
    sizes (a chunk part-filled), different biases per state, a turning string (sine and cosine of the half
    angle) and a stationary stretch (the series), both in a block that changes over, and 2 s steps, whose
    Earth-rate rotation (1.5e-4 rad) takes the sine and cosine too."""
    state, dtheta, dv, dt, bg, ba = _sigma_batch(rng, m, 200)
    for lo, hi, step in ((0, 100, dt), (100, 200, dt), (50, 150, dt), (100, 110, 2.0)):
        ref = [x.copy() for x in state]
        new = [x.copy() for x in state]
        kstrap.propagate_batch_serial(*ref, dtheta[lo:hi], dv[lo:hi], step, bg, ba)
        _sigma_all_chunks(*new, dtheta[lo:hi], dv[lo:hi], step, bg, ba)
        for a, b in zip(ref, new):
            np.testing.assert_array_equal(b, a)
    # the series threshold was crossed both ways in the blocks: turning steps above it, standing ones below
    assert np.radians(10.0) * dt > 1e-4 > np.abs(dtheta[100:]).max() * np.sqrt(3) + np.abs(bg).max() * dt * 2
    assert earth.OMEGA_IE * 2.0 > 1e-4


def test_inverse_mechanization_steps_back_to_the_reference(case1_reference):
    """From each reference state, one NumPy step with the inverse's increments gives the next reference state."""
    ref = case1_reference.slice(120000, 120400)  # drilling, string turning
    dtheta, dv = kimu.inverse_mechanization(ref.lat, ref.lon, ref.h, ref.v_n, ref.q_bn, ref.dt)
    for k in range(2, len(ref)):
        pos = np.array([ref.lat[k - 1], ref.lon[k - 1], ref.h[k - 1]])
        q, v, _ = _numpy_step(ref.q_bn[k - 1], ref.v_n[k - 1], pos, dtheta[k - 1], dv[k - 1], dtheta[k - 2],
                              dv[k - 2], ref.dt)
        _same_rotation(q, ref.q_bn[k], 1e-15)
        np.testing.assert_allclose(v, ref.v_n[k], rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- filters


def _state(rng):
    return _quats(rng, 1)[0], rng.normal(0, 0.1, 3), np.array([0.89, -1.99, 700.0]), rng.normal(0, 1e-5, 3), \
        rng.normal(0, 1e-2, 3)


def test_boxplus_and_boxminus_against_numpy_and_scipy(rng):
    q0, v0, p0, bg0, ba0 = _state(rng)
    d = rng.normal(0, 1.0, (31, 15)) * np.r_[[5.0] * 3, [0.1] * 3, [0.05] * 3, [1e-5] * 3, [1e-2] * 3]
    q, v, pos, bg, ba = kfilt.boxplus_kernel(q0, v0, p0, bg0, ba0, d)
    R_M, R_N = earth.radii_of_curvature(p0[0])
    pos_ref = p0 + np.column_stack([d[:, 1] / (R_M + p0[2]), d[:, 0] / ((R_N + p0[2]) * np.cos(p0[0])), d[:, 2]])
    np.testing.assert_allclose(pos, pos_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, v0 + d[:, 3:6], rtol=0, atol=0)
    np.testing.assert_allclose(bg, bg0 + d[:, 9:12], rtol=0, atol=0)
    np.testing.assert_allclose(ba, ba0 + d[:, 12:15], rtol=0, atol=0)
    _same_rotation(q, (Rotation.from_rotvec(d[:, 6:9]) * _scipy(q0)).as_quat(scalar_first=True), 1e-15)
    back = kfilt.boxminus_kernel(q, v, pos, bg, ba, q0, v0, p0, bg0, ba0)
    np.testing.assert_allclose(back[:, :3], d[:, :3], rtol=0, atol=2e-9)  # latitude rounding: 1e-16 rad = 0.6 nm
    np.testing.assert_allclose(back[:, 3:], d[:, 3:], rtol=1e-12, atol=1e-17)
    # the attitude part against scipy: the rotation vector of q_i conj(q0)
    np.testing.assert_allclose(back[:, 6:9], (_scipy(q) * _scipy(q0).inv()).as_rotvec(), rtol=0, atol=1e-15)


def _spd(rng, n=15):
    A = rng.normal(size=(n, n)) * np.r_[[0.2] * 3, [0.01] * 3, [1e-3] * 3, [2e-5] * 3, [7e-3] * 3, [0.3] * (n - 15)]
    return A.T @ A + np.diag(np.r_[[0.04] * 3, [1e-4] * 3, [1e-6] * 3, [4e-10] * 3, [5e-5] * 3, [0.1] * (n - 15)])


@pytest.mark.parametrize("n", [15, 16, 18])
def test_sigma_points_are_sigma_deviations_then_boxplus(rng, n):
    # the UKF's draw, once compiled: bit for bit what filters.sigma_deviations and filters.boxplus give
    from mwd import filters

    q0, v0, p0, bg0, ba0 = _state(rng)
    x = filters.NavStates(q0[None], v0[None], p0[None], bg0[None], ba0[None])
    for _ in range(5):
        P = _spd(rng, n)
        scale = filters._sigma_scale(n, 0.5, 0.0)
        ok, d, q, v, pos, bg, ba = kfilt.sigma_points(q0, v0, p0, bg0, ba0, np.linalg.cholesky(scale * P))
        d_ref = filters.sigma_deviations(P, 0.5, 0.0)
        X = filters.boxplus(x, d_ref)
        assert ok
        for a, b in zip((d, q, v, pos, bg, ba), (d_ref, X.q, X.v, X.pos, X.bg, X.ba)):
            np.testing.assert_array_equal(a, b)
    L = np.linalg.cholesky(_spd(rng, n))
    L[3, 2] = np.nan
    assert not kfilt.sigma_points(q0, v0, p0, bg0, ba0, L)[0]


def test_sigma_mean_is_the_boxplus_and_boxminus_about_the_mean(rng):
    from mwd import filters

    q0, v0, p0, bg0, ba0 = _state(rng)
    x = filters.NavStates(q0[None], v0[None], p0[None], bg0[None], ba0[None])
    X = filters.boxplus(x, filters.sigma_deviations(_spd(rng), 0.5, 0.0))
    Wm, Wc = filters.merwe_weights(15, 0.5, 2.0, 0.0)
    mean_d = Wm @ filters.boxminus(X, X.take(0))
    xq, xv, xpos, xbg, xba, r, rw = kfilt.sigma_mean(X.q, X.v, X.pos, X.bg, X.ba, mean_d[None, :], Wc)
    xbar = filters.boxplus(X.take(0), mean_d)
    r_ref = filters.boxminus(X, xbar)
    for a, b in zip((xq, xv, xpos, xbg, xba, r, rw), (xbar.q, xbar.v, xbar.pos, xbar.bg, xbar.ba, r_ref,
                                                      r_ref * Wc[:, None])):
        np.testing.assert_array_equal(a, b)


# --------------------------------------------------------------------------- sensors


def test_triad_compose_against_numpy(rng):
    n = 3000
    u, f = rng.normal(0, 1, (n, 3)), rng.normal(0, 5, (n, 3))
    u[:5] = 0.0  # sign(0) = 0: no asymmetry term
    T, Tdot, V = rng.normal(20, 5, n), rng.normal(0, 0.01, n), rng.uniform(0, 3, n)
    s, a, M, b0 = rng.normal(0, 1e-3, 3), rng.normal(0, 1e-4, 3), rng.normal(0, 1e-3, (3, 3)), rng.normal(0, 1e-2, 3)
    temp, t_signs, v_signs = rng.normal(0, 1e-4, 3), np.array([1.0, -1.0, 1.0]), np.array([-1.0, 1.0, 1.0])
    extra, noise = rng.normal(0, 1e-3, (n, 3)), rng.normal(0, 1, (n, 3))
    g_sens, vib_bias, noise_scale, vib_noise, limit, dt = 1e-4, 2e-3, 0.05, 0.3, 2.5, 0.01
    args = (u, f, T, Tdot, V, s, a, M, b0, temp, t_signs, g_sens, vib_bias, v_signs)
    out = ksens.triad_compose(*args, extra, noise, noise_scale, vib_noise, limit, dt, np.empty((n, 3)))
    tb = temp[0] * T + temp[1] * T * T + temp[2] * Tdot
    y = u * (1 + s + a * np.sign(u)) + u @ M.T + b0 + tb[:, None] * t_signs + g_sens * f \
        + vib_bias * V[:, None] * v_signs
    ref = np.clip(y + extra + (noise_scale * (1 + vib_noise * V))[:, None] * noise, -limit, limit) * dt
    assert np.any(np.abs(out) == limit * dt)  # the clipping is exercised
    np.testing.assert_allclose(out, ref, rtol=1e-14, atol=1e-17)
    # without the optional (0, 3) arrays
    bare = ksens.triad_compose(*args, np.zeros((0, 3)), np.zeros((0, 3)), noise_scale, vib_noise, np.inf, dt,
                               np.empty((n, 3)))
    np.testing.assert_allclose(bare, y * dt, rtol=1e-14, atol=1e-17)
    # written over its own input (u, and f as u for an accelerometer triad): the same bits
    u2 = u.copy()
    over = ksens.triad_compose(u2, f, *args[2:], extra, noise, noise_scale, vib_noise, limit, dt, u2)
    assert over is u2 and np.array_equal(over, out)
    f2 = f.copy()
    same = ksens.triad_compose(f, f, *args[2:], extra, noise, noise_scale, vib_noise, limit, dt, np.empty((n, 3)))
    over_f = ksens.triad_compose(f2, f2, *args[2:], extra, noise, noise_scale, vib_noise, limit, dt, f2)
    assert np.array_equal(over_f, same)


# --------------------------------------------------------------------------- the filter loops' helpers


def test_solve_is_numbas_linalg_solve_bit_for_bit(rng):
    # kfilt.solve makes numba's np.linalg.solve's LAPACK call (dgesv on Fortran-ordered copies): the same bits,
    # on the layouts the filter loops pass (a lower Cholesky factor, its transpose, a block of S; b transposed).
    # numba's solve copies both operands to Fortran order before dgesv, so its bits do not depend on the
    # operands' layouts: the reference is called on C-ordered copies, one compile instead of one per layout pair
    import numba

    solve_c = numba.njit(lambda a, b: np.linalg.solve(a, b))

    def ref(a, b):
        return solve_c(np.ascontiguousarray(a), np.ascontiguousarray(b))

    for n in (1, 3, 7, 15):
        for _ in range(20):
            S = _spd(rng, 15)[:n, :n]
            L = np.linalg.cholesky(S)
            B = rng.normal(size=(15, n))
            for a, b in ((L, B.T), (L.T, B.T), (S, B[:1].T), (L, np.asfortranarray(B.T))):
                x = kfilt.solve(a, b)
                np.testing.assert_array_equal(x, ref(a, b))
                np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-9 * np.abs(b).max())
    with pytest.raises(np.linalg.LinAlgError):
        kfilt.solve(np.zeros((3, 3)), np.ones((3, 1)))
    bad = np.eye(3)
    bad[1, 2] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        kfilt.solve(bad, np.ones((3, 1)))


def test_elementwise_helpers_are_the_array_expressions(rng):
    P = rng.normal(size=(15, 15))
    want = 0.5 * (P + P.T)
    kfilt.symmetrize(P)
    np.testing.assert_array_equal(P, want)
    A, B, out = rng.normal(size=(4, 5)), rng.normal(size=(4, 5)), np.empty((4, 5))
    kfilt.add_into(out, A, B)
    np.testing.assert_array_equal(out, A + B)
    kfilt.set_mat(out, A)
    np.testing.assert_array_equal(out, A)
    v = np.empty(5)
    kfilt.set_vec(v, B[2])
    np.testing.assert_array_equal(v, B[2])


def test_the_filter_loops_epoch_helpers_are_their_array_expressions(rng):
    # what the compiled EKF and reduced-UKF loops share at each epoch, against the NumPy lines they replace
    dtheta, dv = rng.normal(size=(10, 3)), rng.normal(size=(10, 3))
    pdth, pdv = np.full((1, 3), np.nan), np.full((1, 3), np.nan)
    kfilt.previous_increments(dtheta, dv, 4, pdth, pdv)
    np.testing.assert_array_equal(pdth[0], dtheta[3])
    np.testing.assert_array_equal(pdv[0], dv[3])
    kfilt.previous_increments(dtheta, dv, 0, pdth, pdv)
    assert not pdth.any() and not pdv.any()

    n_z, kinds, nrow, z, Rd, ang = kfilt.stack_scratch(np.array([3, 1, 2], np.int64))
    assert n_z == 6 and kinds.shape == nrow.shape == (3,) and z.shape == Rd.shape == (6,)
    assert ang.dtype == np.bool_ and ang.shape == (6,) and not ang.any()

    q0 = rng.normal(size=4)
    q0 /= np.linalg.norm(q0)
    x = [q0[None].copy(), rng.normal(size=(1, 3)), np.array([[0.9, -1.9, 300.0]]), rng.normal(size=(1, 3)),
         rng.normal(size=(1, 3))]
    dx = rng.normal(scale=1e-3, size=(1, 17))  # two augmented states after the 15: left alone
    want = kfilt.boxplus_kernel(*(a[0] for a in x), dx)
    kfilt.correct_state(*x, dx)
    for got, w in zip(x, want):
        np.testing.assert_array_equal(got, w)

    P = _spd(rng, 17)
    outs = [np.zeros((3, 4)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)),
            np.zeros((3, 15))]
    kfilt.record_state(1, *x, P, *outs)
    for got, w in zip(outs[:5], x):
        np.testing.assert_array_equal(got[1], w[0])
        assert not got[[0, 2]].any()
    np.testing.assert_array_equal(outs[5][1], np.sqrt(np.diag(P)[:15]))


@pytest.mark.parametrize("mid", [True, False])
def test_error_transition_is_its_array_expression(rng, mid):
    # Phi = I + F T + (F T)^2 / 2, written element by element: bit for bit the compiled array expression
    import numba

    ref = numba.njit(lambda F, T: np.eye(15) + F * T + 0.5 * (F @ F) * T * T)
    q0, v0, p0, bg0, ba0 = _state(rng)
    q1 = _quats(rng, 1)[0]
    dv = rng.normal(0, 1e-3, (150, 3)) + [0.0, 0.0, 0.098]
    F, C = np.empty((15, 15)), np.empty((3, 3))
    Phi = kfilt.error_transition(q0, q1, mid, p0, v0, ba0, dv, 20, 120, 1.0, F, C)
    np.testing.assert_array_equal(Phi, ref(F, 1.0))
    assert F[3, 12] == -C[0, 0] and F[5, 2] > 0.0 and F[0, 3] == 1.0
