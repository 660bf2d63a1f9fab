"""Kernels of :mod:`mwd.sensors`: one pass over the samples of a triad; the vibration velocity."""

import numpy as np
from numba import njit, prange

from .attitude import dcm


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


@njit(cache=True)
def vibration_velocity_kernel(q, f_vib, dt, chunk):
    """``v_k = sum_{j<k} C_bn(q[j + 1]) f_vib[j] dt`` (n + 1, 3), as :func:`mwd.sensors.vibration_velocity` sums it.

    ``q`` (n + 1, 4) the attitude quaternions at the reference samples,
    ``f_vib`` (n, 3) the vibration specific force in body axes (m/s^2).
    The sum runs in blocks of ``chunk`` samples, each block's running sum
    started from zero and added to the total at the block's start, so
    that the result is that of the NumPy code bit for bit.
    """
    n = f_vib.shape[0]
    out = np.zeros((n + 1, 3))
    C = np.empty((3, 3))
    t0, t1, t2 = 0.0, 0.0, 0.0
    for a in range(0, n, chunk):
        b = min(a + chunk, n)
        c0, c1, c2 = 0.0, 0.0, 0.0
        for j in range(a, b):
            dcm(q[j + 1], C)
            # the terms summed as numpy.einsum("nij,nj->ni") sums three (its two-lane loop: j = 0 and 2, then 1)
            d0 = ((C[0, 0] * f_vib[j, 0] + C[0, 2] * f_vib[j, 2]) + C[0, 1] * f_vib[j, 1]) * dt
            d1 = ((C[1, 0] * f_vib[j, 0] + C[1, 2] * f_vib[j, 2]) + C[1, 1] * f_vib[j, 1]) * dt
            d2 = ((C[2, 0] * f_vib[j, 0] + C[2, 2] * f_vib[j, 2]) + C[2, 1] * f_vib[j, 1]) * dt
            if j == a:  # a cumulative sum starts at its first term (keeps a -0.0)
                c0, c1, c2 = d0, d1, d2
            else:
                c0, c1, c2 = c0 + d0, c1 + d1, c2 + d2
            out[j + 1, 0] = t0 + c0
            out[j + 1, 1] = t1 + c1
            out[j + 1, 2] = t2 + c2
        t0, t1, t2 = out[b, 0], out[b, 1], out[b, 2]
    return out
