"""The faster paths of a run against the code they replace: the same numbers, bit for bit where promised.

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

from mwd import files


def test_quantization_in_place_is_the_diff_of_the_rounded_sum():
    """The in-place steps of :func:`mwd.sensors._triad_errors` give np.diff(round(cumsum / q) * q) bit for bit."""
    from mwd import sensors

    rng = np.random.default_rng(3)
    n = 2000
    u = rng.normal(0.0, 1e-3, (n, 3))
    p = sensors.TriadErrors(quantization=1e-6)
    on = ("quantization",).__contains__
    T = np.zeros(n)
    own = u.copy()  # _triad_errors writes the increments over the mean rates it is given
    got = sensors._triad_errors(own, 0.01, p, lambda name: rng, on, n, T, T, T, True, own, None, (), {}, "gyro")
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
        monkeypatch.setattr(_kernels, "cache_is_cold", lambda filter_name=None: cold)
        assert cli.main(["simulate", "case1", "--filter", "ekf"]) == cli.EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert err.count("compiling the numerical kernels once") == expected
        assert "stopped after the note" in err
