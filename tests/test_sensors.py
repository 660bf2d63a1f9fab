"""Tests of mwd.sensors: each error term has the stated size and shape.

Outside references: the discrete-time white-noise scaling sigma = N /
sqrt(dt); thesis eqs. 4.6-4.10; the presets' sources, each named at its
values (thesis Table 5-1, the STIM300, ADXRS150 and ADXL105 datasheets,
Groves 2013 tables 4.1-4.2). The Allan deviation is tested in test_allan.py.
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


# SI factors written out here, independently of mwd.units and mwd.quantities
_DEG_H = math.pi / 180 / 3600  # deg/h in rad/s
_SQRT_H = 60.0  # sqrt(1 h) in sqrt(s)
_G = 9.80665  # standard gravity, m/s^2

# (preset, triad, field, SI value); the numbers as printed in each preset's source
PRESET_VALUES = [
    # thesis Table 5-1 (ranges from the STIM300 datasheet, magnetometer after Williamson 2000)
    ("thesis_table_5_1", "gyro", "bias", 4 * _DEG_H),
    ("thesis_table_5_1", "gyro", "scale_factor", 300e-6),
    ("thesis_table_5_1", "gyro", "white_noise", 1.5 * math.pi / 180 / _SQRT_H),
    ("thesis_table_5_1", "gyro", "g_sensitivity", 5 * _DEG_H / _G),
    ("thesis_table_5_1", "gyro", "vibration_bias", 1 * _DEG_H),
    ("thesis_table_5_1", "gyro", "temp_linear", 0.04 * _DEG_H),
    ("thesis_table_5_1", "gyro", "range", 400 * math.pi / 180),
    ("thesis_table_5_1", "accel", "bias", 0.75e-3 * _G),
    ("thesis_table_5_1", "accel", "scale_factor", 300e-6),
    ("thesis_table_5_1", "accel", "white_noise", 60e-6 * _G),
    ("thesis_table_5_1", "accel", "temp_quadratic", 10e-6 * _G),
    ("thesis_table_5_1", "accel", "range", 10 * _G),
    ("thesis_table_5_1", "mag", "bias", 70.0),
    ("thesis_table_5_1", "mag", "scale_factor", 1600e-6),
    # STIM300 datasheet TS1524: gyro bias instability 0.5 deg/h, ARW 0.15 deg/sqrt(h), SF 500 ppm,
    # 1 deg/h/g, 1 mrad, 400 deg/s; accelerometer (10 g) 0.05 mg, VRW 0.06 m/s/sqrt(h), 0.75 mg, 300 ppm
    ("stim300", "gyro", "bias_instability", 0.5 * _DEG_H),
    ("stim300", "gyro", "white_noise", 0.15 * math.pi / 180 / _SQRT_H),
    ("stim300", "gyro", "scale_factor", 500e-6),
    ("stim300", "gyro", "g_sensitivity", 1 * _DEG_H / _G),
    ("stim300", "gyro", "misalignment", 1e-3),
    ("stim300", "gyro", "range", 400 * math.pi / 180),
    ("stim300", "accel", "bias_instability", 0.05e-3 * _G),
    ("stim300", "accel", "white_noise", 0.06 / _SQRT_H),
    ("stim300", "accel", "bias", 0.75e-3 * _G),
    ("stim300", "accel", "range", 10 * _G),
    # ADXRS150 datasheet: +-150 deg/s, 0.05 deg/s/sqrt(Hz), 0.2 deg/s/g; ADXL105: +-5 g, 225 ug/sqrt(Hz)
    ("adxrs150_adxl105", "gyro", "range", 150 * math.pi / 180),
    ("adxrs150_adxl105", "gyro", "white_noise", 0.05 * math.pi / 180),
    ("adxrs150_adxl105", "gyro", "g_sensitivity", 0.2 * math.pi / 180 / _G),
    ("adxrs150_adxl105", "accel", "range", 5 * _G),
    ("adxrs150_adxl105", "accel", "white_noise", 225e-6 * _G),
    # Groves (2013), tables 4.1 and 4.2: tactical grade 1 deg/h, 0.05 deg/sqrt(h), 0.3 mg;
    # navigation grade 0.005 deg/h, 0.002 deg/sqrt(h), 30 ug
    ("tactical", "gyro", "bias", 1 * _DEG_H),
    ("tactical", "gyro", "white_noise", 0.05 * math.pi / 180 / _SQRT_H),
    ("tactical", "accel", "bias", 0.3e-3 * _G),
    ("navigation", "gyro", "bias", 0.005 * _DEG_H),
    ("navigation", "gyro", "white_noise", 0.002 * math.pi / 180 / _SQRT_H),
    ("navigation", "accel", "bias", 30e-6 * _G),
]


@pytest.mark.parametrize("name, triad, key, value", PRESET_VALUES)
def test_presets_hold_their_sources_values_in_si(name, triad, key, value):
    m = sensors.load_preset(name)
    assert getattr(getattr(m, triad), key) == pytest.approx(value, rel=1e-12)


def test_every_preset_is_checked_against_its_source():
    from mwd.paths import DATA_DIR

    assert {p.stem for p in (DATA_DIR / "presets").glob("*.yaml")} == {v[0] for v in PRESET_VALUES}


def test_preset_values_in_datasheet_units():
    m = sensors.load_preset("stim300")
    t = sensors.load_preset("thesis_table_5_1")
    assert t.gyro.white_noise == pytest.approx(10 * m.gyro.white_noise)  # Table 5-1: ten times the datasheet's ARW
    assert t.accel.bias == pytest.approx(m.accel.bias)  # the same 0.75 mg


@pytest.mark.parametrize(
    "d, message",
    [
        ({"gyro": {"bias": "4 deg/h", "colour": "1 deg/h"}}, "gyro.colour: unknown key"),
        ({"gyro": {"bias": 4}}, "gyro.bias: 4 needs a unit"),
        ({"accel": {"white_noise": "-60 ug/sqrt(Hz)"}}, "accel.white_noise: a standard deviation cannot be negative"),
        ({"gyro": {"bias": "4 furlongs"}}, "gyro.bias: unknown unit"),
        ({"mag": {"bias": "-3 nT"}}, "mag.bias: a standard deviation cannot be negative"),
        ({"imu": {}}, "imu: unknown key"),
        ({"gyro": {"bias": "4 ppm"}}, r"gyro.bias: '4 ppm' is in a unit of ratio; this key takes angular rate"),
        ({"accel": {"bias": "1 deg/h"}}, r"accel.bias: '1 deg/h' is in a unit of angular rate; this key takes "
                                         r"acceleration"),
        ({"accel": {"temp_linear": "5 ppm/degC"}}, r"accel.temp_linear: .* ratio per degC; this key takes "
                                                   r"acceleration per degC"),
        ({"gyro": {"white_noise": "0.15 deg/h"}}, r"gyro.white_noise: .* takes angle random walk"),
        ({"accel": {"g_sensitivity": "1 deg/h/g"}}, r"accel.g_sensitivity: unknown key"),
        ({"mag": {"bias": "70 mg"}}, r"mag.bias: .* takes magnetic flux density"),
        ({"gyro": {"range": "-5 deg/s"}}, r"preset: gyro: range, quantization: must not be negative"),
        ({"gyro": 5}, r"preset: gyro: expected a mapping of error terms, got 5"),
        ({"name": 5}, r"preset: name: expected text, got 5"),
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


def test_rate_random_walk_grows_with_the_square_root_of_time(static_hour):
    # an hour at rest: the walk's growth does not depend on the motion
    ref, ideal = static_hour
    K = 1e-6  # rad/s/sqrt(s)
    model = SensorModel(gyro=TriadErrors(random_walk=K))
    ends = []
    for seed in range(40):
        out = only("random_walk", ideal, ref, model, seed=seed)
        ends.append(out.imu.omega_ib_b[-1] - ideal.omega_ib_b[-1])
    T = ideal.t[-1] - ideal.t[0]
    # 120 draws of a N(0, K^2 T) end value: their std within 4 standard errors
    assert np.std(ends) == pytest.approx(K * math.sqrt(T), rel=4 / math.sqrt(2 * 120))


def test_overwrite_gives_the_same_data_in_the_ideal_arrays(case1_reference, case1_imu):
    from mwd import imu

    ref = case1_reference.slice(0, 30001)
    B = imu.ideal_magnetometer(ref, "2018-01-01")
    ideal = case1_imu.__class__(case1_imu.t[:30000], case1_imu.dtheta[:30000], case1_imu.dv[:30000], case1_imu.dt)
    from mwd import scenarios

    model = scenarios.load_scenario("case1").model
    env = Environment(vibration_drilling=2.0)
    kept = sensors.corrupt(ideal, ref, model, env, seed=8, mag_ideal=B)
    mine = imu.IMUData(ideal.t, ideal.dtheta.copy(), ideal.dv.copy(), ideal.dt)
    B2 = B.copy()
    over = sensors.corrupt(mine, ref, model, env, seed=8, mag_ideal=B2, overwrite=True)
    assert over.imu.dtheta is mine.dtheta and over.imu.dv is mine.dv and over.mag is B2
    for a, b in ((kept.imu.dtheta, over.imu.dtheta), (kept.imu.dv, over.imu.dv), (kept.mag, over.mag),
                 (kept.vibration_velocity, over.vibration_velocity)):
        assert np.array_equal(a, b)
    assert not np.array_equal(kept.mag, B)  # the magnetometer errors are on
    # without overwrite the inputs are left as they were
    assert not np.array_equal(ideal.dtheta, mine.dtheta)
    assert np.array_equal(ideal.dtheta, imu.ideal_imu(ref).dtheta)
