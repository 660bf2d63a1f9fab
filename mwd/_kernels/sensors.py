"""Kernels of :mod:`mwd.sensors`: one pass over the samples of a triad."""

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def triad_compose(u, f, T, Tdot, V, s, a, M, b0, temp, t_signs, g_sens, vib_bias, v_signs, extra, noise,
                  noise_scale, vib_noise, limit, dt):
    """Measured increments of one triad from its mean rates ``u`` (n, 3) (see :mod:`mwd.sensors`).

    Per sample: scale factor with asymmetry, misalignment ``M u``, biases
    (constant, temperature ``(temp . [T, T^2, dT/dt]) * t_signs``,
    g-sensitivity ``g_sens f``, vibration ``vib_bias V v_signs``, and the
    precomputed ``extra`` (n, 3) or (0, 3)), white noise ``noise_scale (1 +
    vib_noise V) noise`` (``noise`` (n, 3) or (0, 3)), clipping at
    ``limit``, times ``dt``.
    """
    n = u.shape[0]
    out = np.empty((n, 3))
    has_extra = extra.shape[0] == n
    has_noise = noise.shape[0] == n
    for i in prange(n):
        tb = temp[0] * T[i] + temp[1] * T[i] * T[i] + temp[2] * Tdot[i]
        sc = noise_scale * (1.0 + vib_noise * V[i])
        for c in range(3):
            x = u[i, c]
            sg = 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
            y = x * (1.0 + s[c] + a[c] * sg)
            y += M[c, 0] * u[i, 0] + M[c, 1] * u[i, 1] + M[c, 2] * u[i, 2]
            y += b0[c] + tb * t_signs[c] + g_sens * f[i, c] + vib_bias * V[i] * v_signs[c]
            if has_extra:
                y += extra[i, c]
            if has_noise:
                y += sc * noise[i, c]
            if y > limit:
                y = limit
            elif y < -limit:
                y = -limit
            out[i, c] = y * dt
    return out
