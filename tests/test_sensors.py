"""Tests of mwd.sensors: each error term has the stated size and shape.

Outside references: the discrete-time white-noise scaling sigma = N /
sqrt(dt) and the Allan-deviation reading of ARW at tau = 1 s (IEEE std
952-1997; Sensonor's STIM FAQ: "ARW is found at tau = 1 s, bias instability
as the lowest point of the curve"); the Allan deviation of a first-order
Gauss-Markov process (peak 0.618 sigma at 1.89 correlation times, e.g.
El-Sheimy, Hou and Niu 2008), computed here by allantools; the STIM300
datasheet values in data/presets/stim300.yaml; thesis eqs. 4.6-4.10.
"""

import math

import numpy as np
import pytest

from mwd import sensors
from mwd.sensors import Environment, SensorModel, TriadErrors
from mwd.units import DEG, G0, HOUR


def only(term, ideal, ref, model, env=Environment(), seed=3, **kw):
    return sensors.corrupt(ideal, ref, model, env, seed=seed, terms=(term,), **kw)


@pytest.mark.parametrize("rate", [100.0, 20.0])
def test_white_noise_per_sample_std_scales_with_rate(site, rate):
    from conftest import stationary_reference
    from mwd import imu

    ref = stationary_reference(site, 600.0, rate)
    ideal = imu.ideal_imu(ref)
    N_g, N_a = 0.15 * DEG / 60, 0.06 / 60  # 0.15 deg/sqrt(h) and 0.06 m/s/sqrt(h) in SI
    model = SensorModel(gyro=TriadErrors(white_noise=N_g), accel=TriadErrors(white_noise=N_a))
    out = only("noise", ideal, ref, model)
    dw = out.imu.omega_ib_b - ideal.omega_ib_b
    df = out.imu.f_b - ideal.f_b
    n = dw.size
    tol = 4 / math.sqrt(2 * n)  # four standard errors of a sample standard deviation
    assert np.std(dw) == pytest.approx(N_g / math.sqrt(1 / rate), rel=tol)
    assert np.std(df) == pytest.approx(N_a / math.sqrt(1 / rate), rel=tol)


def test_allan_deviation_of_a_static_hour_recovers_arw_vrw_and_accel_bias_instability(static_hour):
    ref, ideal = static_hour
    model = sensors.load_preset("stim300")
    out = sensors.corrupt(ideal, ref, model, seed=11, terms=("noise", "bias_instability"))
    for triad, p, data in (("gyro", model.gyro, out.imu.omega_ib_b - ideal.omega_ib_b),
                           ("accel", model.accel, out.imu.f_b - ideal.f_b)):
        bi = []
        for axis in range(3):
            taus, adev = sensors.allan_deviation(data[:, axis], ref.rate_hz)
            white = adev[np.argmin(np.abs(taus - 1.0))] * math.sqrt(taus[np.argmin(np.abs(taus - 1.0))])
            assert white == pytest.approx(p.white_noise, rel=0.10), (triad, axis)  # ARW/VRW read at 1 s
            bi.append(sensors.fit_allan(taus, adev)[1])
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
    fits = [sensors.fit_allan(*sensors.allan_deviation(data[:, a], ref.rate_hz)) for a in range(3)]
    assert np.mean([f[0] for f in fits]) == pytest.approx(model.gyro.white_noise, rel=0.10)
    assert np.mean([f[1] for f in fits]) == pytest.approx(model.gyro.bias_instability, rel=0.25)


def test_gauss_markov_allan_peak_constant():
    x = np.logspace(-2, 3, 200001)
    g = sensors.gm_allan_deviation(x, 1.0, 1.0)
    assert g.max() == pytest.approx(sensors.GM_ADEV_PEAK, rel=1e-9)
    assert x[np.argmax(g)] == pytest.approx(sensors.GM_ADEV_PEAK_TAU, rel=1e-3)
    assert sensors.GM_ADEV_PEAK == pytest.approx(0.618, abs=1e-3)  # the textbook value


def test_scale_factor_is_proportional_to_the_input(case1_reference, case1_imu):
    model = SensorModel(gyro=TriadErrors(scale_factor=300e-6), accel=TriadErrors(scale_factor=300e-6))
    out = only("scale_factor", case1_imu, case1_reference, model)
    s = out.constants["gyro_scale_factor"]
    big = np.abs(case1_imu.omega_ib_b) > 1e-3
    ratio = (out.imu.omega_ib_b - case1_imu.omega_ib_b) / np.where(big, case1_imu.omega_ib_b, 1)
    for a in range(3):
        if big[:, a].any():
            np.testing.assert_allclose(ratio[big[:, a], a], s[a], rtol=1e-6)
    np.testing.assert_allclose(out.imu.f_b - case1_imu.f_b, case1_imu.f_b * out.constants["accel_scale_factor"],
                               atol=1e-12)


def test_asymmetry_and_misalignment(case1_reference, case1_imu):
    model = SensorModel(gyro=TriadErrors(sf_asymmetry=1e-3, misalignment=1e-3))
    out = sensors.corrupt(case1_imu, case1_reference, model, seed=5, terms=("scale_factor", "misalignment"))
    w, a, M = case1_imu.omega_ib_b, out.constants["gyro_sf_asymmetry"], out.constants["gyro_misalignment"]
    expected = w * (1 + a * np.sign(w)) + w @ M.T
    np.testing.assert_allclose(out.imu.omega_ib_b, expected, atol=1e-15)
    assert np.all(np.diag(M) == 0) and np.abs(M).max() > 0


def test_turn_on_bias_is_a_constant_and_terms_have_their_own_streams(case1_reference, case1_imu):
    model = sensors.load_preset("thesis_table_5_1")
    a = sensors.corrupt(case1_imu, case1_reference, model, seed=9, terms=("bias",))
    b = sensors.corrupt(case1_imu, case1_reference, model, seed=9, terms=("bias", "noise", "temperature"))
    c = sensors.corrupt(case1_imu, case1_reference, model, seed=9, terms=("bias",))
    d = a.imu.omega_ib_b - case1_imu.omega_ib_b
    assert np.ptp(d, axis=0).max() < 1e-15 and np.abs(d[0]).max() > 0
    np.testing.assert_array_equal(a.constants["gyro_bias"], b.constants["gyro_bias"])  # other terms don't move it
    np.testing.assert_array_equal(a.imu.dtheta, c.imu.dtheta)  # a seed fixes the run bit for bit


def test_spawned_seed_sequences_give_independent_streams_and_repeat():
    # siblings spawned from one root (the scenario's sensors and aiding) must not share a stream,
    # and passing the same SeedSequence twice must give the same draws (numpy's spawn key semantics)
    root = np.random.SeedSequence(1)
    s_sensors, s_aiding = root.spawn(2)
    aiding_draw = np.random.default_rng(s_aiding).normal(size=8)
    streams = sensors._streams(s_sensors)
    for name, rng in streams.items():
        assert not np.array_equal(rng.normal(size=8), aiding_draw), name
    again = sensors._streams(s_sensors)
    first = sensors._streams(s_sensors)
    for name in sensors.TERMS:
        np.testing.assert_array_equal(again[name].normal(size=4), first[name].normal(size=4))


def test_temperature_bias_follows_the_profile(case1_reference, case1_imu):
    env = Environment()
    model = sensors.load_preset("thesis_table_5_1")
    out = only("temperature", case1_imu, case1_reference, model, env)
    T, Tdot = sensors.temperature_profile(case1_reference, env)
    dT = 0.5 * (T[1:] + T[:-1]) - env.calibration_temperature
    rate = 0.5 * (Tdot[1:] + Tdot[:-1])
    g = model.gyro
    expected = (g.temp_linear * dT + g.temp_quadratic * dT**2 + g.temp_rate * rate)[:, None] * \
        out.constants["gyro_temperature_signs"]
    np.testing.assert_allclose(out.imu.omega_ib_b - case1_imu.omega_ib_b, expected, atol=1e-15)
    # eq. 4.1: the profile rises with TVD at the gradient, plus the drilling heat
    tvd = case1_reference.pos_w[:, 2]
    assert T[0] == pytest.approx(env.surface_temperature)
    assert np.all(T - env.surface_temperature - env.gradient * tvd >= -1e-9)
    # the drilling heat relaxes while the bit stands still at a connection
    st = case1_reference.stations.iloc[10]
    k = (case1_reference.t > st.t_start_s + 1) & (case1_reference.t < st.t_end_s - 1)
    assert np.all(np.diff(T[k]) < 0)


def test_g_sensitivity_follows_the_specific_force(case1_reference, case1_imu):
    model = sensors.load_preset("thesis_table_5_1")
    out = only("g_sensitivity", case1_imu, case1_reference, model)
    np.testing.assert_allclose(out.imu.omega_ib_b - case1_imu.omega_ib_b, model.gyro.g_sensitivity * case1_imu.f_b,
                               atol=1e-15)
    # 5 deg/h/g at 1 g on the tool axis in the vertical hole: 5 deg/h
    assert abs(out.imu.omega_ib_b[10, 1] - case1_imu.omega_ib_b[10, 1]) / (DEG / HOUR) == pytest.approx(5.0, rel=1e-3)


def test_vibration_on_accelerometers_and_gyros(case1_reference, case1_imu):
    env = Environment(vibration_drilling=2.0, vibration_stationary=0.05)
    model = sensors.load_preset("thesis_table_5_1")
    out = only("vibration", case1_imu, case1_reference, model, env)
    df = out.imu.f_b - case1_imu.f_b
    drilling = out.vibration[1:] == 2.0
    assert np.sqrt(np.mean(df[drilling] ** 2)) == pytest.approx(2.0, rel=0.02)
    assert abs(df[drilling].mean()) < 0.01  # zero mean
    # band-limited: nothing left above the band, little below it
    spec = np.abs(np.fft.rfft(df[drilling][:2**16, 0])) ** 2
    freq = np.fft.rfftfreq(2**16, case1_imu.dt)
    assert spec[(freq > 30)].sum() / spec.sum() < 0.01
    # eq. 4.9: the gyro bias is c_V V on each axis (no gyro noise is on here)
    dw = out.imu.omega_ib_b - case1_imu.omega_ib_b
    np.testing.assert_allclose(np.abs(dw[drilling]), model.gyro.vibration_bias * 2.0, rtol=1e-9)


def test_vibration_amplifies_gyro_noise(case1_reference, case1_imu):
    env = Environment(vibration_drilling=2.0, vibration_stationary=0.0)
    model = SensorModel(gyro=TriadErrors(white_noise=1e-4, vibration_noise=0.25))
    out = sensors.corrupt(case1_imu, case1_reference, model, env, seed=1, terms=("noise", "vibration"))
    dw = out.imu.omega_ib_b - case1_imu.omega_ib_b
    drilling = out.vibration[1:] == 2.0
    ratio = np.std(dw[drilling]) / np.std(dw[~drilling & (out.vibration[1:] == 0)])
    assert ratio == pytest.approx(1 + 0.25 * 2.0, rel=0.02)  # eq. 4.10


def test_shocks_saturation_and_transient(case1_reference, case1_imu):
    from dataclasses import replace

    shocks = (sensors.Shock(3000.0, 1000 * G0, 0, 0.1, count=5, interval=12.0),)
    env = Environment(shocks=shocks, vibration_drilling=0, vibration_stationary=0)
    model = sensors.load_preset("thesis_table_5_1")
    pulse_only = replace(model, accel=replace(model.accel, shock_bias=0.0), gyro=replace(model.gyro, shock_bias=0.0))
    out = sensors.corrupt(case1_imu, case1_reference, pulse_only, env, seed=2,
                          terms=("shock", "saturation", "g_sensitivity"))
    f = out.imu.f_b
    k = slice(300000 - 5, 300000 + 20)
    assert np.abs(f[:, 0]).max() == pytest.approx(model.accel.range)  # clipped at 10 g
    assert np.abs(f[k, 0]).max() == pytest.approx(model.accel.range)
    # a full-cycle pulse has no net velocity change, but clipping it on top of
    # the -3.6 m/s^2 the x axis already feels rectifies it: a false velocity
    raw = sensors.corrupt(case1_imu, case1_reference, pulse_only, env, seed=2, terms=("shock",))
    assert abs(np.sum(raw.imu.f_b[k, 0] - case1_imu.f_b[k, 0]) * case1_imu.dt) < 1e-9
    expected = np.sum(np.clip(raw.imu.f_b[k, 0], -model.accel.range, model.accel.range) - case1_imu.f_b[k, 0])
    assert np.sum(f[k, 0] - case1_imu.f_b[k, 0]) == pytest.approx(expected, rel=1e-9)
    assert abs(expected * case1_imu.dt) > 0.05
    # the gyros see the unclipped 1000 g through the g-sensitivity: 5 deg/h/g x 1000 g
    dw = out.imu.omega_ib_b - case1_imu.omega_ib_b
    assert np.abs(dw[k, 0]).max() / (DEG / HOUR) == pytest.approx(5.0 * 1000 * np.sin(2 * np.pi * 0.25), rel=0.05)
    # the bias transient decays with its time constant
    tr = sensors.corrupt(case1_imu, case1_reference, model, env, seed=2, terms=("shock",))
    d = tr.imu.omega_ib_b[:, 1] - case1_imu.omega_ib_b[:, 1]
    i_after = int((3000.0 + 48.2) * 100)  # after the last pulse
    assert abs(d[i_after + 3000]) == pytest.approx(abs(d[i_after]) * math.exp(-30 / 30.0), rel=0.01)
    # size: each step is drawn with std shock_bias x peak = 0.01 deg/h/g x 1000 g = 10 deg/h per axis;
    # after five steps the largest of three axes is above 0.5 deg/h unless all three are 1-in-50 small
    d3 = np.abs(tr.imu.omega_ib_b[i_after] - case1_imu.omega_ib_b[i_after]) / (DEG / HOUR)
    assert 0.5 < d3.max() < 100


def test_quantization_carries_the_remainder(case1_reference, case1_imu):
    lsb = 1e-7
    model = SensorModel(gyro=TriadErrors(quantization=lsb))
    out = only("quantization", case1_imu, case1_reference, model)
    q = out.imu.dtheta / lsb
    assert np.allclose(q, np.round(q), atol=1e-6)
    # the output's running sum never strays more than half an LSB from the true one
    drift = np.cumsum(out.imu.dtheta, axis=0) - np.cumsum(case1_imu.omega_ib_b * case1_imu.dt, axis=0)
    assert np.abs(drift).max() <= lsb / 2 * (1 + 1e-6)


def test_magnetometer_errors(case1_reference, case1_imu):
    from mwd import imu

    ref = case1_reference.slice(0, 2000)
    B = imu.ideal_magnetometer(ref, "2018-01-01")
    model = SensorModel(mag=sensors.MagnetometerErrors(bias=70, scale_factor=1e-3, noise=0, axial_interference=300))
    out = sensors.corrupt(case1_imu.__class__(case1_imu.t[:1999], case1_imu.dtheta[:1999], case1_imu.dv[:1999],
                                              case1_imu.dt), ref, model, seed=4, terms=("mag",), mag_ideal=B)
    expected = B * (1 + out.constants["mag_scale_factor"]) + out.constants["mag_bias"] + [0, 300, 0]
    np.testing.assert_allclose(out.mag, expected)


@pytest.mark.parametrize("name", ["thesis_table_5_1", "stim300", "adxrs150_adxl105", "tactical", "navigation"])
def test_presets_load(name):
    m = sensors.load_preset(name)
    assert m.gyro.white_noise > 0 and m.accel.white_noise > 0 and m.gyro.range > 0


def test_preset_values_in_datasheet_units():
    m = sensors.load_preset("stim300")
    assert m.gyro.white_noise == pytest.approx(0.15 * DEG / 60)  # 0.15 deg/sqrt(h)
    assert m.gyro.bias_instability == pytest.approx(0.5 * DEG / 3600)
    assert m.accel.white_noise == pytest.approx(0.06 / 60)  # 0.06 m/s/sqrt(h)
    t = sensors.load_preset("thesis_table_5_1")
    assert t.gyro.white_noise == pytest.approx(10 * m.gyro.white_noise)  # Table 5-1: ten times the datasheet's
    assert t.accel.white_noise == pytest.approx(60e-6 * G0)  # 60 ug/sqrt(Hz)
    assert t.accel.bias == pytest.approx(0.75e-3 * G0)


@pytest.mark.parametrize(
    "d, message",
    [
        ({"gyro": {"bias": "4 deg/h", "colour": "1 deg/h"}}, "gyro.colour: unknown key"),
        ({"gyro": {"bias": 4}}, "gyro.bias: 4 needs a unit"),
        ({"accel": {"white_noise": "-60 ug/sqrt(Hz)"}}, "accel.white_noise: a standard deviation cannot be negative"),
        ({"gyro": {"bias": "4 furlongs"}}, "gyro.bias: unknown unit"),
        ({"mag": {"bias": "-3 nT"}}, "mag.bias: a standard deviation cannot be negative"),
        ({"imu": {}}, "imu: unknown key"),
    ],
)
def test_bad_presets_name_the_key(d, message):
    with pytest.raises(ValueError, match=message):
        sensors.preset_from_dict(d)


def test_unknown_term_and_bad_band(case1_reference, case1_imu):
    with pytest.raises(ValueError, match="terms: unknown error term 'wobble'"):
        sensors.corrupt(case1_imu, case1_reference, SensorModel(), terms=("wobble",))
    with pytest.raises(ValueError, match="vibration_band"):
        sensors.corrupt(case1_imu, case1_reference, SensorModel(), Environment(vibration_band=(2, 80)),
                        terms=("vibration",))


def test_rate_random_walk_grows_with_the_square_root_of_time(case1_reference, case1_imu):
    K = 1e-6  # rad/s/sqrt(s)
    model = SensorModel(gyro=TriadErrors(random_walk=K))
    ends = []
    for seed in range(40):
        out = only("random_walk", case1_imu, case1_reference, model, seed=seed)
        ends.append(out.imu.omega_ib_b[-1] - case1_imu.omega_ib_b[-1])
    T = case1_imu.t[-1]
    # 120 draws of a N(0, K^2 T) end value: their std within 4 standard errors
    assert np.std(ends) == pytest.approx(K * math.sqrt(T), rel=4 / math.sqrt(2 * 120))
