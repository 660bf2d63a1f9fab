"""Tests of mwd.allan: the Allan deviation of simulated sensor records gives back the preset's noise.

Outside references: the Allan-deviation reading of ARW at tau = 1 s (IEEE
std 952-1997; Sensonor's STIM FAQ: "ARW is found at tau = 1 s, bias
instability as the lowest point of the curve"); the Allan deviation of a
first-order Gauss-Markov process (peak 0.618 sigma at 1.89 correlation
times, e.g. El-Sheimy, Hou and Niu 2008), computed here by allantools; the
STIM300 datasheet values in data/presets/stim300.yaml.
"""

import math

import numpy as np
import pytest

from mwd import allan, sensors


def test_allan_deviation_of_a_static_hour_recovers_arw_vrw_and_accel_bias_instability(static_hour):
    ref, ideal = static_hour
    model = sensors.load_preset("stim300")
    out = sensors.corrupt(ideal, ref, model, seed=11, terms=("noise", "bias_instability"))
    for triad, p, data in (("gyro", model.gyro, out.imu.omega_ib_b - ideal.omega_ib_b),
                           ("accel", model.accel, out.imu.f_b - ideal.f_b)):
        bi = []
        for axis in range(3):
            taus, adev = allan.allan_deviation(data[:, axis], ref.rate_hz)
            white = adev[np.argmin(np.abs(taus - 1.0))] * math.sqrt(taus[np.argmin(np.abs(taus - 1.0))])
            assert white == pytest.approx(p.white_noise, rel=0.10), (triad, axis)  # ARW/VRW read at 1 s
            bi.append(allan.fit_allan(taus, adev)[1])
        if triad == "accel":
            # three axes, three independent records: their mean within 25 %
            assert np.mean(bi) == pytest.approx(p.bias_instability, rel=0.25)


def test_allan_deviation_recovers_the_gyro_bias_instability_over_12_hours(site):
    # A 0.15 deg/sqrt(h) ARW reaches the 0.5 deg/h floor only at tau = 324 s;
    # the floor lies beyond 1000 s (STIM measures it over 20 h), so one hour
    # cannot resolve it. Twelve hours at 10 Hz do.
    from conftest import stationary_reference
    from mwd import imu

    ref = stationary_reference(site, 12 * 3600.0, rate=10.0)
    ideal = imu.ideal_imu(ref)
    model = sensors.load_preset("stim300")
    out = sensors.corrupt(ideal, ref, model, seed=11, terms=("noise", "bias_instability"))
    data = out.imu.omega_ib_b - ideal.omega_ib_b
    fits = [allan.fit_allan(*allan.allan_deviation(data[:, a], ref.rate_hz)) for a in range(3)]
    assert np.mean([f[0] for f in fits]) == pytest.approx(model.gyro.white_noise, rel=0.10)
    assert np.mean([f[1] for f in fits]) == pytest.approx(model.gyro.bias_instability, rel=0.25)


def test_gauss_markov_allan_peak_constant():
    x = np.logspace(-2, 3, 200001)
    g = allan.gm_allan_deviation(x, 1.0, 1.0)
    assert g.max() == pytest.approx(allan.GM_ADEV_PEAK, rel=1e-9)
    assert x[np.argmax(g)] == pytest.approx(allan.GM_ADEV_PEAK_TAU, rel=1e-3)
    assert allan.GM_ADEV_PEAK == pytest.approx(0.618, abs=1e-3)  # the textbook value
