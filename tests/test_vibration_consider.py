"""The vibration velocity's slow remainder (mwd.consistency.vibration_remainder_variance) and its consider term.

Outside references: the displacement RMS of the band-limited vibration is checked against a time-domain
simulation of the force (white noise through the band's Butterworth filter, scaled to unit RMS, integrated twice,
as mwd.sensors.corrupt makes it); the remainder's variance against the remainders of simulated vibration
velocities (mwd.sensors.vibration_velocity of forces drawn as the sensor simulation draws them) at the stops of a
run, whose mean square over many draws must match the predicted variance within its chi-square interval.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal, stats

from mwd import consistency, filters, scenarios, sensors
from mwd.kinematics import DRILLING


def _unit_band_noise(rng, n, band, rate):
    nyq = 0.5 * rate
    sos = signal.butter(4, [band[0] / nyq, band[1] / nyq], btype="bandpass", output="sos")
    raw = signal.sosfilt(sos, rng.normal(0.0, 1.0, (n, 3)), axis=0)
    imp = signal.sosfilt(sos, np.r_[1.0, np.zeros(4095)])
    return raw / math.sqrt(np.sum(imp ** 2))


def test_the_displacement_rms_is_the_simulated_forces_double_integral():
    rate, band = 100.0, (2.0, 20.0)
    x = _unit_band_noise(np.random.default_rng(4), 400_000, band, rate)[5000:]
    v = np.cumsum(x, axis=0) / rate
    d = np.cumsum(v - v.mean(axis=0), axis=0) / rate
    s = float(np.sqrt(np.mean((d - d.mean(axis=0)) ** 2)))
    assert consistency.vibration_displacement_rms(band, rate) == pytest.approx(s, rel=0.05)


@pytest.fixture(scope="module")
def vib_run(short_scenario):
    shared = scenarios.error_free(short_scenario)
    return short_scenario, shared.ref


def test_the_remainder_at_the_stops_has_the_predicted_variance(vib_run):
    scn, ref = vib_run
    env = scn.environment
    dt = float(ref.t[1] - ref.t[0])
    V = sensors.vibration_level(ref, env)[1:]
    var = consistency.vibration_remainder_variance(ref, env, scn.terms)
    st = ref.stations
    # the mean vibration velocity over the middle of each stop after the first stand: the remainder (the band
    # part averages out over a minute)
    wins = [((ref.t > a + 20) & (ref.t < b - 20)) for a, b in zip(st.t_start_s.iloc[1:], st.t_end_s.iloc[1:])]
    wins = [w for w in wins if w.sum() > 2000]
    assert len(wins) >= 5
    rng = np.random.default_rng(12)
    sq, pred = [], []
    for _ in range(12):
        f = _unit_band_noise(rng, len(V), env.vibration_band, 1.0 / dt) * V[:, None]
        v = sensors.vibration_velocity(ref, f, dt)
        for w in wins:
            sq.append(np.mean(v[w], axis=0) ** 2 / np.mean(var[w]))
    z = np.concatenate(sq)
    # the stops of one draw share their earlier steps: count the draws' last stops only for the interval
    lo, hi = stats.chi2.ppf([0.001, 0.999], 36) / 36
    last = np.array(sq[len(wins) - 1::len(wins)]).ravel()
    assert lo < np.mean(last) < hi, np.mean(last)
    assert 0.6 < np.mean(z) < 1.6, np.mean(z)
    # zero without the vibration term, and it only grows (a random walk of steps)
    assert not consistency.vibration_remainder_variance(ref, env, ("bias",)).any()
    assert np.all(np.diff(var) >= 0) and var[-1] > 0


def test_considering_the_remainder_changes_the_reported_velocity_covariance_only(vib_run):
    scn, ref = vib_run
    scn = replace(scn, velocity_truth="vibrating")
    on = replace(scn, filter=replace(scn.filter, consider_vibration=True))
    a = scenarios.run(scn, "ekf", full_cov=True)
    b = scenarios.run(on, "ekf", full_cov=True)
    np.testing.assert_array_equal(a.estimates.v, b.estimates.v)
    np.testing.assert_array_equal(a.rms.to_numpy(), b.rms.to_numpy())
    var = consistency.vibration_remainder_variance(ref, scn.environment, scn.terms)
    k = np.searchsorted(ref.t, a.estimates.t - 1e-9)
    # at rest only (while drilling the estimate follows the remainder as the truth does)
    var = np.where(ref.mode[k] != DRILLING, var[k], 0.0)
    assert var.max() > 0 and not var[ref.mode[k] == DRILLING].any()
    np.testing.assert_allclose(b.estimates.sigma[:, filters.VEL] ** 2,
                               a.estimates.sigma[:, filters.VEL] ** 2 + var[:, None], rtol=1e-12)
    keep = np.ones(15, bool)
    keep[filters.VEL] = False
    np.testing.assert_array_equal(a.estimates.sigma[:, keep], b.estimates.sigma[:, keep])
    i = np.arange(3, 6)
    np.testing.assert_allclose(b.estimates.cov[:, i, i] - a.estimates.cov[:, i, i], np.repeat(var[:, None], 3, axis=1),
                               atol=1e-18)
    with pytest.raises(ValueError, match="consider_vibration_remainder: variance of shape"):
        consistency.consider_vibration_remainder(a.estimates, np.zeros(3))
    with pytest.raises(ValueError, match="consider_vibration: 'yes' must be true or false"):
        filters.FilterConfig(consider_vibration="yes")
    assert scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml",
                                         "filter": {"consider_vibration": True}}).filter.consider_vibration
