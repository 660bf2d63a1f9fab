"""Tests of mwd.updates: the registry of update kinds.

Every registered kind's compiled model and noise (which the compiled EKF loop
calls) against its NumPy ones (which the UKF and the Python EKF call), names
unknown to the registry refused, and the models against geometry from
outside the filters: the tool axis from mwd.attitude, local coordinates from
mwd.earth, the minimum-curvature position from mwd.survey.
"""

import numpy as np
import pytest

from mwd import attitude, earth, filters, updates
from mwd.aiding import AidingConfig
from mwd.survey import Survey
from mwd.units import DEG, wrap_pi


def _random_states(rng, site, m=40):
    q = attitude.quat_normalize(rng.normal(size=(m, 4)))
    v = rng.normal(0.0, 0.3, (m, 3))
    pos = np.column_stack([site.lat + rng.normal(0.0, 2e-5, m), site.lon + rng.normal(0.0, 2e-5, m),
                           site.h - rng.uniform(0.0, 1500.0, m)])
    return filters.NavStates(q, v, pos, np.zeros((m, 3)), np.zeros((m, 3)))


def _random_aux(rng, kind):
    values = {"inc1": rng.uniform(0.05, 1.5), "azi1": rng.uniform(0.0, 2 * np.pi), "d_md": rng.uniform(0.0, 30.0),
              "north_s": rng.normal(0.0, 100.0), "east_s": rng.normal(0.0, 100.0), "tvd_s": rng.uniform(0, 1500),
              "md_sigma": 0.2, "position_floor": 0.05, "bearing": float(rng.integers(0, 2))}
    return np.array([values[p] for p in kind.params])


def test_the_registry_is_the_stacking_order_with_one_angle():
    assert updates.KIND_NAMES == ("velocity", "cupt", "zupt", "station", "heading")
    assert [k.code for k in updates.KINDS] == list(range(updates.N_KINDS))
    assert [k.name for k in updates.KINDS if any(k.angles)] == ["heading"]
    velocity = updates.kind("velocity")
    assert [velocity.rows(AidingConfig(velocity_form=f)) for f in ("vector", "magnitude")] == [3, 1]
    assert velocity.sizes == (3, 1)


@pytest.mark.parametrize("name", updates.KIND_NAMES)
def test_compiled_model_and_noise_are_the_numpy_ones(site, name):
    kind = updates.kind(name)
    rng = np.random.default_rng(kind.code)
    r0, Cen = updates.origin_frame(site)
    for rows in kind.sizes:
        for trial in range(4):
            X = _random_states(rng, site)
            aux = _random_aux(rng, kind)
            Z_np = kind.model(X, aux, site, rows)
            Z_c = updates.compiled_model_batch(kind.code, X.q, X.v, X.pos, aux, r0, Cen, rows)
            assert Z_np.shape == Z_c.shape == (len(X), rows)
            ang = np.array(kind.angles[:rows])
            d = Z_c - Z_np
            d[:, ang] = wrap_pi(d[:, ang])
            scale = np.maximum(np.abs(Z_np), 1.0)
            assert np.all(np.abs(d) <= 1e-12 * scale), (name, rows, np.abs(d / scale).max())
            r = rng.uniform(1e-4, 1e-1, rows)
            for i in range(3):
                x = X.take(i)
                np.testing.assert_allclose(updates.compiled_noise_one(kind.code, x.q[0], r, aux, rows),
                                           kind.noise(x, r, aux), rtol=1e-12, atol=0)


def test_kinds_unknown_to_the_registry_are_refused(site):
    with pytest.raises(ValueError, match=r"update kind: 'position' is not registered .*known: velocity, cupt"):
        updates.kind("position")
    with pytest.raises(ValueError, match="update kind: 'position'"):
        updates.make_update("position", np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match=r"heading: model parameters \[\] must be \['bearing'\]"):
        updates.make_update("heading", [0.1], [[1e-4]])
    with pytest.raises(ValueError, match=r"zupt: z \(2,\) and R \(3, 3\)"):
        updates.make_update("zupt", np.zeros(2), np.eye(3))
    with pytest.raises(ValueError, match=r"zupt: z \(1,\) and R \(1, 1\) .* rows in \(3,\)"):
        updates.make_update("zupt", [0.0], [[1.0]])
    # a code without a branch in the compiled dispatch is an error, not a silent zero
    X = _random_states(np.random.default_rng(0), site, 1)
    r0, Cen = updates.origin_frame(site)
    with pytest.raises(ValueError, match="no compiled model"):
        updates.compiled_model_batch(updates.N_KINDS, X.q, X.v, X.pos, np.zeros(0), r0, Cen, 3)
    with pytest.raises(ValueError, match="no compiled noise"):
        updates.compiled_noise_one(updates.N_KINDS, X.q[0], np.ones(3), np.zeros(0), 3)


def test_velocity_and_heading_models_follow_the_tool_axis(site):
    # a tool moving 0.1 m/s along its own axis (mwd.attitude's body y): body velocity (0, 0.1, 0),
    # speed 0.1, heading the azimuth - or, near vertical, the bearing of body z (azimuth + toolface)
    inc = np.array([30.0, 89.0, 2.0]) * DEG
    azi = np.array([208.2, 10.0, 300.0]) * DEG
    tf = np.array([40.0, 250.0, 5.0]) * DEG
    C = attitude.C_bn_from_inc_azi_tf(inc, azi, tf)
    v_n = 0.1 * C[:, :, 1]
    X = filters.NavStates(attitude.quat_from_C(C), v_n, np.tile([site.lat, site.lon, site.h], (3, 1)),
                          np.zeros((3, 3)), np.zeros((3, 3)))
    np.testing.assert_allclose(updates.make_update("velocity", np.zeros(3), np.eye(3)).h(X),
                               np.tile([0.0, 0.1, 0.0], (3, 1)), atol=1e-15)
    np.testing.assert_allclose(updates.make_update("velocity", [0.0], [[1.0]]).h(X)[:, 0], 0.1, rtol=1e-14)
    h = updates.make_update("heading", [0.0], [[1.0]], bearing=False).h(X)[:, 0]
    np.testing.assert_allclose(wrap_pi(h - azi), 0.0, atol=1e-12)
    h = updates.make_update("heading", [0.0], [[1.0]], bearing=True).h(X)[:, 0]
    np.testing.assert_allclose(wrap_pi(h - azi - tf), 0.0, atol=1e-12)


def test_cupt_is_zero_on_the_minimum_curvature_arc(site):
    # a state at the MCM position of mwd.survey 25 m past a station, with the survey's attitude there
    s = Survey.from_degrees([0.0, 500.0, 525.0], [0.0, 20.0, 24.0], [0.0, 110.0, 118.0], tie_on=(0, 0, 0))
    p = s.positions()
    lat, lon, h = earth.geodetic_from_local(p[2], site)
    C = attitude.C_bn_from_inc_azi_tf(s.inc[2], s.azi[2], 0.3)
    X = filters.NavStates(attitude.quat_from_C(C)[None], np.zeros((1, 3)), np.array([[lat, lon, h]]),
                          np.zeros((1, 3)), np.zeros((1, 3)))
    u = updates.make_update("cupt", np.zeros(3), np.eye(3), origin=site, inc1=s.inc[1], azi1=s.azi[1], d_md=25.0,
                            north_s=p[1, 0], east_s=p[1, 1], tvd_s=p[1, 2], md_sigma=0.2, position_floor=0.05)
    np.testing.assert_allclose(u.h(X), 0.0, atol=1e-6)


def test_compiled_local_coordinates_are_earths(site):
    pos = np.array([[site.lat, site.lon, site.h], [site.lat - 1e-4, site.lon + 2e-4, site.h - 600.0],
                    [site.lat + 0.01, site.lon - 0.02, -50.0]])
    X = filters.NavStates(np.zeros((3, 4)), np.zeros((3, 3)), pos, np.zeros((3, 3)), np.zeros((3, 3)))
    np.testing.assert_allclose(updates.h_position(X, site),
                               earth.local_from_geodetic(pos[:, 0], pos[:, 1], pos[:, 2], site), rtol=0, atol=1e-9)


def test_one_epoch_is_its_row_of_the_table(short_run):
    # the filters tabulate all epochs at once; epoch_updates tabulates one: the same updates
    res = short_run("ekf")
    m = res.measurements
    x = filters.NavStates(res.estimates.q[:1], res.estimates.v[:1], res.estimates.pos[:1], np.zeros((1, 3)),
                          np.zeros((1, 3)))
    epochs = np.arange(m.t.size)
    table = updates.tabulate(m, epochs, m.config)
    seen = set()
    # the epochs either side of every change of mode, and the first station fixes
    for j in np.r_[np.nonzero(np.diff(m.mode))[0], m.station_epoch[m.station_epoch >= 0][:4]]:
        for i in (j, j + 1):
            a = updates.updates_at(table, i, x, res.ref.origin)
            b = updates.epoch_updates(m, i, x, res.ref.origin, m.config)
            assert [u.name for u in a] == [u.name for u in b]
            for ua, ub in zip(a, b):
                np.testing.assert_array_equal(ua.z, ub.z)
                np.testing.assert_array_equal(ua.R, ub.R)
            seen |= {u.name for u in a}
    assert seen == set(updates.KIND_NAMES)


def test_the_stacked_epoch_is_the_stack_of_its_updates(short_run):
    # the UKF's loop stacks an epoch straight from the table (stacked_at) and evaluates the stack compiled
    # (compiled_images): bit for bit the Update objects of updates_at, stacked, and their NumPy models
    res = short_run("ekf")
    m, est, origin = res.measurements, res.estimates, res.ref.origin
    epochs = np.arange(m.t.size)
    table = updates.tabulate(m, epochs, m.config)
    r0, Cen = updates.origin_frame(origin)
    rng = np.random.default_rng(3)
    seen = set()
    for i in np.r_[np.nonzero(np.diff(m.mode))[0], m.station_epoch[m.station_epoch >= 0][:4], [0, 50]]:
        x = filters.NavStates(est.q[i:i + 1], est.v[i:i + 1], est.pos[i:i + 1], np.zeros((1, 3)), np.zeros((1, 3)))
        P = np.diag(np.r_[[0.3] * 3, [0.02] * 3, [2e-3] * 3, [1e-5] * 3, [1e-2] * 3] ** 2)
        X = filters.boxplus(x, filters.sigma_deviations(P * rng.uniform(0.5, 2.0), 0.5, 0.0))
        ups = updates.updates_at(table, i, x, origin)
        codes, rows, z, rd, ang = updates.stacked_at(table, i, x)
        assert [updates.KIND_NAMES[c] for c in codes] == [u.name for u in ups]
        assert rows.tolist() == [u.z.size for u in ups]
        if not ups:
            assert z.size == rd.size == ang.size == 0
            continue
        z_ref, R_ref, h_ref, ang_ref, _ = filters._stack(ups)
        np.testing.assert_array_equal(z, z_ref)
        np.testing.assert_array_equal(np.diag(rd), R_ref)
        np.testing.assert_array_equal(ang, ang_ref)
        Z = updates.compiled_images(codes, rows, table.aux[i], X.q, X.v, X.pos, r0, Cen, z.size)
        np.testing.assert_array_equal(Z, h_ref(X))
        seen |= {u.name for u in ups}
    assert seen == set(updates.KIND_NAMES)


def test_the_cupt_noise_is_numpys_mcm_sigma(site):
    # the CUPT's noise at the estimate, compiled: bit for bit the NumPy composition it replaced
    from mwd.aiding import mcm_position_sigma
    from mwd.survey import dogleg

    kind = updates.kind("cupt")
    rng = np.random.default_rng(11)
    for _ in range(300):
        X = _random_states(rng, site, m=1)
        aux = _random_aux(rng, kind)
        aux[6], aux[7] = rng.uniform(0.05, 0.5), rng.uniform(0.01, 0.2)  # the MD sigma and the floor (m)
        r = rng.uniform(0.0, 0.1, 3) ** 2
        inc, azi, _ = filters.tool_angles_batch(X.q)
        inc2, azi2 = float(inc[0]), float(azi[0])
        beta = np.asarray(dogleg(aux[0], aux[1], inc2, azi2))
        sig = mcm_position_sigma(aux[0], aux[1], inc2, azi2, beta, aux[6], aux[7])
        np.testing.assert_array_equal(kind.noise(X, r, aux), np.sqrt(sig**2 + r) ** 2)
