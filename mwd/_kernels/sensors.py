"""Kernels of :mod:`mwd.sensors`: one pass over the samples of a triad."""

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def triad_compose(u, f, T, Tdot, V, s, a, M, b0, temp, t_signs, g_sens, vib_bias, v_signs, extra, noise,
                  noise_scale, vib_noise, limit, dt, out):
    """Measured increments of one triad from its mean rates ``u`` (n, 3) (see :mod:`mwd.sensors`).

    Per sample: scale factor with asymmetry, misalignment ``M u``, biases
    (constant, temperature ``(temp . [T, T^2, dT/dt]) * t_signs``,
    g-sensitivity ``g_sens f``, vibration ``vib_bias V v_signs``, and the
    precomputed ``extra`` (n, 3) or (0, 3)), white noise ``noise_scale (1 +
    vib_noise V) noise`` (``noise`` (n, 3) or (0, 3)), clipping at
    ``limit``, times ``dt``, written to ``out`` (n, 3), which may be ``u`` or ``f`` itself: a sample's
    three outputs are written after its inputs are read. Returns ``out``.
    """
    n = u.shape[0]
    has_extra = extra.shape[0] == n
    has_noise = noise.shape[0] == n
    for i in prange(n):
        tb = temp[0] * T[i] + temp[1] * T[i] * T[i] + temp[2] * Tdot[i]
        sc = noise_scale * (1.0 + vib_noise * V[i])
        e0 = e1 = e2 = w0 = w1 = w2 = 0.0
        if has_extra:
            e0, e1, e2 = extra[i, 0], extra[i, 1], extra[i, 2]
        if has_noise:
            w0, w1, w2 = noise[i, 0], noise[i, 1], noise[i, 2]
        u0, u1, u2 = u[i, 0], u[i, 1], u[i, 2]
        y0 = _axis(0, u0, u0, u1, u2, f[i, 0], tb, V[i], s, a, M, b0, t_signs, g_sens, vib_bias, v_signs,
                   has_extra, e0, has_noise, sc, w0, limit, dt)
        y1 = _axis(1, u1, u0, u1, u2, f[i, 1], tb, V[i], s, a, M, b0, t_signs, g_sens, vib_bias, v_signs,
                   has_extra, e1, has_noise, sc, w1, limit, dt)
        y2 = _axis(2, u2, u0, u1, u2, f[i, 2], tb, V[i], s, a, M, b0, t_signs, g_sens, vib_bias, v_signs,
                   has_extra, e2, has_noise, sc, w2, limit, dt)
        out[i, 0], out[i, 1], out[i, 2] = y0, y1, y2
    return out


@njit(cache=True, inline="always")
def _axis(c, x, u0, u1, u2, fc, tb, Vi, s, a, M, b0, t_signs, g_sens, vib_bias, v_signs, has_extra, e, has_noise,
          sc, w, limit, dt):
    """One axis ``c`` of :func:`triad_compose` for one sample (the same operations in the same order)."""
    sg = 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
    y = x * (1.0 + s[c] + a[c] * sg)
    y += M[c, 0] * u0 + M[c, 1] * u1 + M[c, 2] * u2
    y += b0[c] + tb * t_signs[c] + g_sens * fc + vib_bias * Vi * v_signs[c]
    if has_extra:
        y += e
    if has_noise:
        y += sc * w
    if y > limit:
        y = limit
    elif y < -limit:
        y = -limit
    return y * dt
