"""The faster paths of a run against the code they replace: the same numbers, bit for bit where promised.

* the compiled vibration velocity (:func:`mwd._kernels.sensors.vibration_velocity_kernel`) against the NumPy
  sum it replaced (``einsum`` of the DCMs with the force, then a cumulative sum per block);
* the in-place sensor-error arithmetic of :func:`mwd.sensors.corrupt` against the same draws composed with
  fresh arrays (the quantization written as ``np.diff(np.round(np.cumsum(x) / q) * q, prepend=0)``);
* :func:`mwd.files.csv_text` against ``pandas.DataFrame.to_csv``, byte for byte;
* the compiled-kernel cache check behind the command line's "compiling once" line.

No timing here: the speed is measured in ``benchmarks/``.
"""

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from mwd import attitude, files
from mwd._kernels import sensors as ksens


def _vibration_velocity_numpy(q_bn, f_vib, dt, chunk):
    """The NumPy code that :func:`mwd.sensors.vibration_velocity` ran before it was compiled."""
    out = np.zeros((f_vib.shape[0] + 1, 3))
    total = np.zeros(3)
    for a in range(0, f_vib.shape[0], chunk):
        b = min(a + chunk, f_vib.shape[0])
        dv = np.einsum("nij,nj->ni", attitude.C_from_quat(q_bn[a + 1:b + 1]), f_vib[a:b]) * dt
        out[a + 1:b + 1] = total + np.cumsum(dv, axis=0)
        total = out[b]
    return out


@pytest.mark.parametrize("chunk", [1, 7, 1000, 5000])
def test_vibration_velocity_kernel_is_the_numpy_sum(chunk):
    rng = np.random.default_rng(11)
    n = 3001
    q = rng.normal(size=(n + 1, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    f = rng.normal(0.0, 2.0, (n, 3)) * np.exp(rng.normal(0.0, 3.0, (n, 3)))
    f[5] = [-0.0, 0.0, -0.0]
    expected = _vibration_velocity_numpy(q, f, 0.01, chunk)
    got = ksens.vibration_velocity_kernel(q, f, 0.01, chunk)
    # same terms in the same order: equal to rounding everywhere (and bit for bit with numpy's einsum
    # summing a length-3 axis as (j=0 + j=2) + j=1, as it does on x86-64)
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())
    assert got[0].tolist() == [0.0, 0.0, 0.0]


def test_vibration_velocity_integrates_a_constant_force():
    """A constant 1 m/s^2 along body x of a tool held level, pointing north: v_n grows by dt per sample along
    north, whatever the block size."""
    n = 2500
    q = np.tile(attitude.quat_from_C(attitude.C_bn_from_inc_azi_tf(np.pi / 2, 0.0, 0.0)), (n + 1, 1))
    C = attitude.C_from_quat(q[0])
    f = np.tile([1.0, 0.0, 0.0], (n, 1))
    for chunk in (1, 100, 10_000):
        v = ksens.vibration_velocity_kernel(q, f, 0.01, chunk)
        np.testing.assert_allclose(v[-1], C[:, 0] * n * 0.01, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(v[1], C[:, 0] * 0.01, rtol=1e-15, atol=1e-15)


def test_quantization_in_place_is_the_diff_of_the_rounded_sum():
    """The in-place steps of :func:`mwd.sensors._triad_errors` give np.diff(round(cumsum / q) * q) bit for bit."""
    from mwd import sensors

    rng = np.random.default_rng(3)
    n = 2000
    u = rng.normal(0.0, 1e-3, (n, 3))
    p = sensors.TriadErrors(quantization=1e-6)
    on = ("quantization",).__contains__
    T = np.zeros(n)
    got = sensors._triad_errors(u, 0.01, p, lambda name: rng, on, n, T, T, T, True, u, None, (), {}, "gyro")
    incr = u * 0.01
    expected = np.diff(np.round(np.cumsum(incr, axis=0) / 1e-6) * 1e-6, axis=0, prepend=0.0)
    assert np.array_equal(got, expected)


def test_csv_text_is_pandas_to_csv_byte_for_byte():
    rng = np.random.default_rng(0)
    n = 300
    df = pd.DataFrame(rng.normal(size=(n, 5)) * 10.0 ** rng.integers(-12, 14, 5), columns=list("abcde"))
    df.iloc[::7, 2] = np.nan
    df.iloc[5, 3], df.iloc[6, 3], df.iloc[7, 3] = np.inf, -0.0, -np.inf
    df["mode"] = rng.integers(0, 2, n).astype(np.int8)
    df["flag"] = df.a > 0
    df["f32"] = (rng.normal(size=n) / 3).astype(np.float32)
    df["big"] = rng.integers(-2**62, 2**62, n)
    for frame in (df, df.iloc[:0], df.iloc[:1], df.assign(text="x"), df.rename(columns={"a": "a,b"})):
        for ff in ("%.10g", "%.4f", "%.3e"):
            assert files.csv_text(frame, ff) == frame.to_csv(index=False, float_format=ff, lineterminator="\n")


def test_cache_check_sees_an_empty_numba_cache(tmp_path):
    """With NUMBA_CACHE_DIR pointing at an empty folder nothing is cached: the check says cold."""
    code = "from mwd._kernels import cache_is_cold; print(cache_is_cold())"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "empty"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "True"


def test_simulate_says_once_that_it_compiles(monkeypatch, capsys, tmp_path):
    """A cold cache gives one line on stderr before the run; a warm one says nothing."""
    from mwd import _kernels, cli, scenarios

    def stop(*a, **k):
        raise ValueError("stopped after the note")

    monkeypatch.setattr(scenarios, "run", stop)
    for cold, expected in ((True, 1), (False, 0)):
        monkeypatch.setattr(_kernels, "cache_is_cold", lambda: cold)
        assert cli.main(["simulate", "case1", "--filter", "ekf"]) == cli.EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert err.count("compiling the numerical kernels once") == expected
        assert "stopped after the note" in err
