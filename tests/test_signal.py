"""mwd._signal: scipy.signal's lfilter, sosfilt and butter, bit for bit, without importing scipy.signal.

The reference is SciPy itself (``scipy.signal``), called on the same inputs:
every fast path must give its bytes, and every other call must be SciPy's own.
"""

import json

import numpy as np
import pytest
from scipy import signal as sp

from mwd import _signal


@pytest.fixture
def x2():
    return np.random.default_rng(7).normal(size=(50_001, 3))


@pytest.mark.parametrize("b, a", [
    ([0.01], [1.0, -0.999]),  # the temperature memory of mwd.sensors (b = dt)
    ([1.0], [1.0, -0.5]),  # the Gauss-Markov bias instability and the MD error of mwd.aiding
    ([0.2, 0.3, -0.1], [1.0, -0.4, 0.2, 0.05]),
    ([1.0, 2.0, 3.0, 4.0], [1.0, 0.1]),
])
def test_lfilter_is_scipys_bits(b, a, x2):
    x1 = np.ascontiguousarray(x2[:, 1])
    for out, ref in ((_signal.lfilter(b, a, x2, axis=0), sp.lfilter(b, a, x2, axis=0)),
                     (_signal.lfilter(b, a, x1), sp.lfilter(b, a, x1)),
                     (_signal.lfilter(b, a, x2[::2, 2]), sp.lfilter(b, a, x2[::2, 2]))):  # a strided view: SciPy's
        assert _same(out, ref)


def _same(out, ref):
    """The same bytes in the same memory layout (later sums over the result take their terms in that order)."""
    return (out.shape == ref.shape and out.dtype == ref.dtype and out.strides == ref.strides
            and out.tobytes(order="A") == ref.tobytes(order="A"))


def test_lfilter_hands_the_rest_to_scipy(x2):
    b, a = [1.0, 0.5], [2.0, -0.5]  # a[0] != 1: SciPy normalises
    assert _signal.lfilter(b, a, x2, axis=0).tobytes() == sp.lfilter(b, a, x2, axis=0).tobytes()
    assert np.array_equal(_signal.lfilter([1.0], [1.0, -0.5], x2, axis=1), sp.lfilter([1.0], [1.0, -0.5], x2, axis=1))
    y, zf = _signal.lfilter([1.0], [1.0, -0.5], x2[:, 0], zi=[0.3])
    y_ref, zf_ref = sp.lfilter([1.0], [1.0, -0.5], x2[:, 0], zi=[0.3])
    assert np.array_equal(y, y_ref) and np.array_equal(zf, zf_ref)
    ints = np.arange(10)
    assert np.array_equal(_signal.lfilter([1.0], [1.0, -0.5], ints), sp.lfilter([1.0], [1.0, -0.5], ints))


@pytest.mark.parametrize("band", [(2.0, 20.0), (0.5, 45.0), (10.0, 12.0)])
def test_sosfilt_and_butter_are_scipys_bits(band, x2, tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(_signal, "_designs", {})
    wn = [band[0] / 50.0, band[1] / 50.0]  # 100 Hz, as the sensors' vibration band
    sos = _signal.butter(4, wn, btype="bandpass", output="sos")
    ref = sp.butter(4, wn, btype="bandpass", output="sos")
    assert sos.tobytes() == ref.tobytes()
    assert _same(_signal.sosfilt(sos, x2, axis=0), sp.sosfilt(ref, x2, axis=0))  # SciPy's is Fortran-ordered
    impulse = np.r_[1.0, np.zeros(4095)]
    assert _same(_signal.sosfilt(sos, impulse), sp.sosfilt(ref, impulse))
    # anything else is SciPy's
    assert np.array_equal(_signal.sosfilt(sos, x2, axis=1), sp.sosfilt(ref, x2, axis=1))
    assert np.array_equal(_signal.sosfiltfilt(sos, x2, axis=0), sp.sosfiltfilt(ref, x2, axis=0))
    b, a = _signal.butter(4, wn, btype="bandpass")
    b_ref, a_ref = sp.butter(4, wn, btype="bandpass")
    assert np.array_equal(b, b_ref) and np.array_equal(a, a_ref)


def test_butter_designs_come_back_from_the_cache_file(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(_signal, "_designs", {})
    wn = [0.04, 0.4]
    ref = sp.butter(4, wn, btype="bandpass", output="sos")
    _signal.butter(4, wn, btype="bandpass", output="sos")
    path = tmp_path / "butter-sos.json"
    (key, rows), = json.loads(path.read_text()).items()
    assert np.array([[float.fromhex(v) for v in r] for r in rows]).tobytes() == ref.tobytes()
    # a later process reads the file: a design written there is what it returns (SciPy is not asked)
    monkeypatch.setattr(_signal, "_designs", {})
    path.write_text(json.dumps({key: [[(2.0 * float.fromhex(v)).hex() for v in r] for r in rows]}))
    assert np.array_equal(_signal.butter(4, wn, btype="bandpass", output="sos"), 2.0 * ref)
    # a damaged file, or a design of the wrong shape, is designed again (and the file mended)
    for text in ("{not json", json.dumps({key: [[1.0, 2.0]]}), json.dumps([1, 2])):
        monkeypatch.setattr(_signal, "_designs", {})
        path.write_text(text)
        assert _signal.butter(4, wn, btype="bandpass", output="sos").tobytes() == ref.tobytes()
    monkeypatch.setattr(_signal, "_designs", {})
    assert _signal.butter(4, wn, btype="bandpass", output="sos").tobytes() == ref.tobytes()
    # a cache folder that cannot be written: SciPy designs it every time, nothing fails
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocked / "sub"))
    monkeypatch.setattr(_signal, "_designs", {})
    assert _signal.butter(4, [0.1, 0.2], btype="bandpass", output="sos").tobytes() == \
        sp.butter(4, [0.1, 0.2], btype="bandpass", output="sos").tobytes()
