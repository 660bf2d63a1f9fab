"""The three :mod:`scipy.signal` functions a simulation calls, bit for bit, without importing :mod:`scipy.signal`.

Importing :mod:`scipy.signal` costs about 0.9 s of CPU (it imports
:mod:`scipy.stats` and builds the docstrings of its array-API wrappers),
more than a third of what ``python -m mwd simulate`` imports, for three
functions the sensor errors and the aiding call:

* :func:`lfilter`: the direct form II transposed recursion of
  ``scipy.signal.lfilter`` (its C loop, the same operations in the same order),
  for an ``a`` with ``a[0] == 1`` and no initial conditions;
* :func:`sosfilt`: the second-order sections of ``scipy.signal.sosfilt`` (its
  Cython loop, the same operations in the same order), without initial
  conditions;
* :func:`butter`: the second-order sections of ``scipy.signal.butter``, computed
  by SciPy once and kept in a small cache file beside numba's caches (a
  design is 6 numbers per section; the key holds SciPy's version, the
  order, the band and the type), so that a warm run needs no SciPy signal
  code at all.

The results come back in SciPy's memory layout too (``sosfilt``'s of a 2-D
signal is Fortran-ordered): later sums and products over them take their
terms in the order the layout gives, so the same bits in another layout
would change a run's last digits. Anything else (other arguments, other
functions such as ``sosfiltfilt``) is ``scipy.signal``'s own, imported when
first asked for. ``tests/test_signal.py`` compares every fast path with
SciPy, bit for bit and layout for layout.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from numba import njit

#: the cache file of :func:`butter` (in ``NUMBA_CACHE_DIR`` when that is set, as numba's own caches)
_DESIGN_FILE = "butter-sos.json"
_designs = {}


def _scipy_signal():
    from scipy import signal  # noqa: PLC0415 - the whole point: only when a path needs it (0.9 s of CPU)

    return signal


def __getattr__(name):
    """Every other name of :mod:`scipy.signal`, from SciPy."""
    if name.startswith("__"):
        raise AttributeError(name)
    return getattr(_scipy_signal(), name)


@njit(cache=True)
def _lfilter_columns(b, a, x):
    """``scipy.signal.lfilter(b, a, x, axis=0)`` of a 2-D float ``x``, ``a[0] == 1``, ``len(a) == len(b) >= 2``."""
    n, m = x.shape
    order = b.size
    y = np.empty((n, m))
    z = np.zeros(order - 1)
    for j in range(m):
        z[:] = 0.0
        for k in range(n):
            xn = x[k, j]
            yn = z[0] + b[0] * xn
            for i in range(order - 2):
                z[i] = z[i + 1] + xn * b[i + 1] - yn * a[i + 1]
            z[order - 2] = xn * b[order - 1] - yn * a[order - 1]
            y[k, j] = yn
    return y


@njit(cache=True)
def _sosfilt_columns(sos, x):
    """``scipy.signal.sosfilt(sos, x, axis=0).T`` of a 2-D float ``x``, zero initial conditions: (m, n)."""
    n, m = x.shape
    sections = sos.shape[0]
    y = np.empty((m, n))
    zi = np.zeros((sections, 2))
    for j in range(m):
        zi[:, :] = 0.0
        for k in range(n):
            x_cur = x[k, j]
            for s in range(sections):
                x_new = sos[s, 0] * x_cur + zi[s, 0]
                zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
                zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
                x_cur = x_new
            y[j, k] = x_cur
    return y


def _columns(x, axis):
    """A C-ordered float64 ``x`` as a 2-D array filtered along its axis 0, or None when the fast path does not apply."""
    if not isinstance(x, np.ndarray) or x.dtype != np.float64 or x.ndim not in (1, 2) or not x.flags.c_contiguous:
        return None
    if x.ndim == 1 and axis in (0, -1):
        return x[:, None]
    if x.ndim == 2 and axis in (0, -2):
        return x
    return None


def lfilter(b, a, x, axis=-1, zi=None):
    """``scipy.signal.lfilter(b, a, x, axis, zi)``, bit for bit.

    The recursion runs compiled here for a C-ordered float64 ``x`` of one or
    two dimensions filtered along its first axis, float ``b`` and ``a`` with
    ``a[0] == 1`` and ``len(a) >= 2``, and no ``zi``; anything else goes to
    SciPy.

    Parameters
    ----------
    b, a : array_like (nb,), (na,)
        Numerator and denominator coefficients.
    x : ndarray (n,) or (n, m)
        The signal(s).
    axis : int
        The axis along which to filter.
    zi : array_like, optional
        Initial conditions (then SciPy computes).

    Returns
    -------
    ndarray
        The filtered signal, shaped as ``x``.
    """
    bb = np.asarray(b, dtype=float).ravel() if zi is None else None
    aa = np.asarray(a, dtype=float).ravel() if zi is None else None
    cols = _columns(x, axis) if zi is None else None
    if cols is None or aa.size < 2 or aa[0] != 1.0 or bb.size < 1 or np.ndim(b) != 1 or np.ndim(a) != 1:
        return _scipy_signal().lfilter(b, a, x, axis=axis, zi=zi)
    order = max(aa.size, bb.size)
    bb = np.concatenate([bb, np.zeros(order - bb.size)])
    aa = np.concatenate([aa, np.zeros(order - aa.size)])
    return _lfilter_columns(bb, aa, cols).reshape(x.shape)  # C order, as SciPy's


def sosfilt(sos, x, axis=-1, zi=None):
    """``scipy.signal.sosfilt(sos, x, axis, zi)``, bit for bit.

    Compiled here for a C-ordered float64 ``x`` of one or two dimensions
    filtered along its first axis, a float ``sos`` (sections, 6) with ``sos[:, 3] == 1`` and no
    ``zi``; anything else goes to SciPy.

    Parameters
    ----------
    sos : array_like (sections, 6)
        Second-order sections ``b0, b1, b2, a0, a1, a2``.
    x, axis, zi
        As :func:`lfilter`; the result is shaped as ``x``.
    """
    s = np.asarray(sos)
    cols = _columns(x, axis) if zi is None else None
    if cols is None or s.dtype != np.float64 or s.ndim != 2 or s.shape[1] != 6 or s.shape[0] < 1 \
            or not (s[:, 3] == 1.0).all():
        return _scipy_signal().sosfilt(sos, x, axis=axis, zi=zi)
    # SciPy filters a C-ordered copy with the signals as rows and hands back its transpose: the same memory order
    # here (later sums and products over the result take their terms in the order its layout gives)
    y = _sosfilt_columns(np.ascontiguousarray(s), cols)
    return y[0] if x.ndim == 1 else y.T


def _design_path():
    folder = os.environ.get("NUMBA_CACHE_DIR")
    return Path(folder) / _DESIGN_FILE if folder else Path(__file__).resolve().parent / "__pycache__" / _DESIGN_FILE


def _read_designs(path):
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def butter(N, Wn, btype="low", analog=False, output="ba", fs=None):
    """``scipy.signal.butter(N, Wn, btype, analog, output, fs)``, bit for bit.

    A digital design with ``output="sos"`` and no ``fs`` is computed by SciPy
    the first time and kept in a cache file (``butter-sos.json`` in
    ``__pycache__`` beside this module, or in ``NUMBA_CACHE_DIR``), the
    numbers as exact hexadecimal floats, keyed by SciPy's version, ``N``,
    ``btype`` and ``Wn``; later calls read it back. A cache that cannot be
    read or written is left alone (SciPy then designs the filter every time).

    Returns
    -------
    ndarray (sections, 6) or tuple
        As ``scipy.signal.butter``.
    """
    wn = np.atleast_1d(np.asarray(Wn, dtype=float))
    if output != "sos" or analog or fs is not None or wn.ndim != 1 or not isinstance(N, int):
        return _scipy_signal().butter(N, Wn, btype=btype, analog=analog, output=output, fs=fs)
    import scipy  # noqa: PLC0415 - its version only (scipy's package module is already imported by numba)

    key = " ".join([scipy.__version__, str(N), str(btype)] + [float(w).hex() for w in wn])
    rows = _designs.get(key)
    path = _design_path()
    if rows is None:
        rows = _read_designs(path).get(key)
    try:
        sos = np.array([[float.fromhex(v) for v in r] for r in rows], dtype=float)
        if sos.ndim != 2 or sos.shape[1] != 6 or sos.shape[0] < 1:
            raise ValueError
    except (TypeError, ValueError):
        sos = np.asarray(_scipy_signal().butter(N, wn, btype=btype, output="sos"), dtype=float)
        rows = [[float(v).hex() for v in r] for r in sos]
        designs = _read_designs(path)
        designs[key] = rows
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(designs, indent=0, sort_keys=True), encoding="utf-8")
            os.replace(tmp, path)
        except OSError:
            pass
    _designs[key] = rows
    return sos
