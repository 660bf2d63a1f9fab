"""Allan deviation: the characterization of inertial sensor noise (IEEE Std 952-1997, annex C).

:func:`allan_deviation` computes the overlapping Allan deviation of a rate
record (with allantools), :func:`gm_allan_deviation` is the closed form for
a first-order Gauss-Markov process, and :func:`fit_allan` reads white noise
and a Gauss-Markov bias instability back from a curve. The package defines a
sensor's ``bias_instability`` as the peak of the Gauss-Markov hump,
:data:`GM_ADEV_PEAK` times the process' standard deviation.
"""

from __future__ import annotations

import math

import numpy as np

#: peak of the Allan deviation of a first-order Gauss-Markov process of unit
#: standard deviation, reached at an averaging time of 1.8927 correlation times
GM_ADEV_PEAK = 0.6173642830660973
#: the averaging time of that peak, in correlation times
GM_ADEV_PEAK_TAU = 1.8926704430299823


def gm_allan_deviation(tau, sigma, corr_time):
    """Allan deviation of a first-order Gauss-Markov process of std ``sigma`` and correlation time ``corr_time``.

    ``sigma_A^2 = sigma^2 / x^2 (2x - 3 + 4 e^-x - e^-2x)`` with ``x = tau / corr_time``; it peaks at
    :data:`GM_ADEV_PEAK` ``sigma`` for ``x =`` :data:`GM_ADEV_PEAK_TAU`.
    """
    x = np.asarray(tau, dtype=float) / corr_time
    xs = np.maximum(x, 1e-2)
    exact = (2 * xs - 3 + 4 * np.exp(-xs) - np.exp(-2 * xs)) / xs**2
    series = 2.0 / 3.0 * x - 0.5 * x**2 + 7.0 / 30.0 * x**3  # the exact form cancels for small x
    return sigma * np.sqrt(np.where(x < 1e-2, series, exact))


def allan_deviation(rate_data, rate_hz, tau_max=None, n_taus=40):
    """Overlapping Allan deviation (allantools) of rate samples ``(n,)`` at ``n_taus`` log-spaced taus."""
    import allantools

    rate_data = np.asarray(rate_data, dtype=float)
    tau_max = rate_data.size / rate_hz / 5 if tau_max is None else tau_max
    taus = np.logspace(math.log10(1.0 / rate_hz), math.log10(tau_max), n_taus)
    t, adev, _, _ = allantools.oadev(rate_data, rate=rate_hz, data_type="freq", taus=taus)
    return np.asarray(t), np.asarray(adev)


def fit_allan(taus, adev):
    """Fit white noise plus a Gauss-Markov bias to an Allan deviation curve.

    Returns ``(white, bias_instability, corr_time)``: the white-noise density
    (ARW or VRW, the curve's value at 1 s), the Gauss-Markov hump's peak
    (the bias instability as :class:`mwd.sensors.TriadErrors` defines it) and its correlation time.
    A least-squares fit in log space of ``N^2 / tau + GM(tau)^2``.
    """
    taus, adev = np.asarray(taus, float), np.asarray(adev, float)

    def model(t, N, s, tc):
        return 0.5 * np.log(N**2 / t + gm_allan_deviation(t, s, tc) ** 2)

    from scipy.optimize import curve_fit  # noqa: PLC0415 - imported by the fit alone (a simulation needs no optimizer)

    p0 = [adev[0] * math.sqrt(taus[0]), adev.min(), taus[np.argmin(adev)] / 2]
    (N, s, tc), _ = curve_fit(model, taus, np.log(adev), p0=p0, bounds=([0, 0, taus[0]], [np.inf, np.inf, 1e6]))
    return N, GM_ADEV_PEAK * s, tc
