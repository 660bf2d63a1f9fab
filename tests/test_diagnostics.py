"""Tests of mwd.diagnostics against closed forms: a known accelerometer bias gives the tilt
floor b/g; a known rotation gives the fine-alignment row; known heading offsets come back
per stop; a body turning at a constant rate gives the start- and mid-cycle specific-force
errors of the mean of a rotating vector, |f| |mean(exp(-i w t_j)) - 1| (complex arithmetic,
independent of the rotation matrices the package uses)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mwd import diagnostics, earth, imu, kinematics
from mwd.units import DEG


def test_tilt_floor_is_bias_over_g(site):
    rest = kinematics.stationary_reference(site, 20.0, 100.0, azimuth=0.3, toolface=0.5)
    ideal = imu.ideal_imu(rest)
    b_n = np.array([3e-3, -4e-3, 0.02])  # m/s^2, East, North, Up; the vertical part does not tilt
    measured = dataclasses.replace(ideal, dv=ideal.dv + (rest.C_bn(0).T @ b_n) * ideal.dt)
    g = earth.normal_gravity(site.lat, site.h)
    assert diagnostics.tilt_floor(ideal, measured, rest) == pytest.approx(5e-3 / g / DEG, rel=1e-9)


def test_fine_alignment_summary_reads_the_rotation():
    C_true = Rotation.from_euler("zyx", [0.4, 0.1, -0.2]).as_matrix()
    t = np.arange(1.0, 601.0)
    tilt = np.where(t > 300, 0.2, 1.0) * DEG
    rot = Rotation.from_rotvec(np.column_stack([tilt, np.zeros_like(t), np.full_like(t, 2.0 * DEG)]))
    res = SimpleNamespace(t=t, C_bn=rot.as_matrix() @ C_true,
                          sigma_att=np.tile([0.03 * DEG, 0.04 * DEG, 0.5 * DEG], (t.size, 1)))
    row = diagnostics.fine_alignment_summary(res, C_true, tilt_floor_deg=0.16)
    assert row["tilt error, mean of the last 5 min (deg)"] == pytest.approx(0.2, rel=1e-6)
    assert row["tilt error, its std (deg)"] == pytest.approx(0.0, abs=1e-9)
    assert row["heading error after 10 min (deg)"] == pytest.approx(-2.0, rel=1e-4)
    assert row["tilt sigma (deg)"] == pytest.approx(0.05) and row["heading sigma (deg)"] == pytest.approx(0.5)
    assert row["horizontal accelerometer error over g (deg)"] == 0.16


def test_heading_errors_per_stop(site):
    rest = kinematics.stationary_reference(site, 10.0, 10.0, azimuth=0.2, toolface=3.0)
    k = np.arange(0, 101, 10)
    stop = np.repeat([0, 1], [5, 6])
    offset = np.where(stop == 0, 0.3, -0.1) * DEG + np.tile([1e-4, -1e-4], 6)[:k.size]
    bearing = 0.2 + 3.0  # a vertical tool: the heading is the bearing of body z, wrapped across 180 deg
    heading = np.where(k == 50, np.nan, bearing + offset)
    meas = SimpleNamespace(k=k, t=k / 10.0, station_id=stop, epoch_heading=heading,
                           epoch_heading_is_bearing=np.ones(k.size, bool))
    e = diagnostics.magnetometer_heading_errors(rest, meas)
    assert len(e) == k.size - 1
    np.testing.assert_allclose(e.error_deg.to_numpy(), offset[k != 50] / DEG, atol=1e-9)
    per = diagnostics.heading_error_per_stop(e)
    assert list(per["count"]) == [5, 5]
    assert per.loc[0, "mean"] == pytest.approx(0.3, abs=2e-3) and per.loc[1, "mean"] == pytest.approx(-0.1, abs=2e-3)
    assert per["std"].max() < 1e-2


def _turning_body(w, rate_hz=100.0, seconds=20):
    """Body turning at w (rad/s) about the vertical under a constant horizontal specific force."""
    n = int(seconds * rate_hz)
    dt = 1.0 / rate_hz
    f_n = np.array([2.0, 0.0, 9.8])
    ang = w * dt * np.arange(n)
    C_bn = Rotation.from_euler("z", ang[:, None]).as_matrix()  # (n, 3, 3) body to navigation
    dv = np.einsum("nji,j->ni", C_bn, f_n) * dt  # C_nb f_n dt
    ref = SimpleNamespace(rate_hz=rate_hz, dt=dt, C_bn=lambda k: C_bn[k])
    k = np.arange(100, n, 100)
    return ref, SimpleNamespace(dv=dv), k, dt


def test_spurious_specific_force_of_a_turning_body():
    w = 10 * DEG
    ref, meas_imu, k, dt = _turning_body(w)
    mode = np.where(np.arange(k.size) % 2 == 0, kinematics.DRILLING, kinematics.STATIONARY)
    sp = diagnostics.spurious_specific_force(ref, meas_imu, SimpleNamespace(k=k, mode=mode), 1.0, every=1)
    j = np.arange(100)
    start = 2.0 * abs(np.mean(np.exp(1j * w * dt * j)) - 1)
    mid = 2.0 * abs(np.mean(np.exp(1j * w * dt * (j - 50))) - 1)
    assert sp.loc["drilling", "start of cycle, median (m/s^2)"] == pytest.approx(start, rel=1e-9)
    assert sp.loc["drilling", "mid of cycle, median (m/s^2)"] == pytest.approx(mid, rel=1e-6)
    assert start > 0.15 and mid < 0.01


def test_summarize_keeps_the_epochs_and_drops_the_samples():
    stations = kinematics.stationary_reference(earth.SurfaceLocation.from_degrees(51.0, -114.0, 1000.0), 5.0).stations
    ref = SimpleNamespace(stations=stations, origin="site")
    res = SimpleNamespace(scenario="scn", filter_name="ekf", seed=3, ref=ref, measured="big", measurements="m",
                          estimates="est", errors="err", rms="rms", timings={"filter": 1.0})
    s = diagnostics.summarize(res)
    assert (s.scenario, s.filter_name, s.seed, s.measurements, s.estimates, s.errors, s.rms, s.origin) == (
        "scn", "ekf", 3, "m", "est", "err", "rms", "site")
    assert s.stations is stations and s.timings == {"filter": 1.0} and s.timings is not res.timings
    assert not hasattr(s, "ref") and not hasattr(s, "measured")
