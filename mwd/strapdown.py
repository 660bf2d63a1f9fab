"""The strapdown mechanization in the local-level ENU frame (thesis §2.2, Fig. 2-5; §5.2.4).

One step from sample ``k-1`` to ``k`` (Savage 1998; Noureldin et al. 2013,
ch. 5; Shin 2005, ch. 2), with ``zeta = (omega_ie^n + omega_en^n) dt`` at the
start of the step:

* attitude: ``q_k = q(-zeta) * q_{k-1} * q(phi)`` with the rotation vector
  ``phi = dtheta_k + (1/12) dtheta_{k-1} x dtheta_k`` (two-sample coning
  correction);
* velocity: ``v_k = v_{k-1} + C_{k-1} [dv_k + 1/2 dtheta_k x dv_k + (1/12)
  (dtheta_{k-1} x dv_k + dv_{k-1} x dtheta_k)] - 1/2 zeta x (C_{k-1} dv_k)
  + [g - (2 omega_ie + omega_en) x v_{k-1}] dt`` (rotation compensation and
  sculling correction; WGS-84 normal gravity; Coriolis);
* position: trapezoidal velocity; latitude and longitude through the
  meridian and prime-vertical radii at the start of the step (they change by
  about 1e-16 per step) with the mid-step height and cos(latitude).

The kernels are compiled with numba and run either one trajectory with its
history (:func:`mechanize`) or a batch of states - e.g. the 31 sigma points
of a 15-state UKF - over a block of samples, keeping only the final states
(:func:`propagate_batch`); a batch of several states runs with the states
side by side in the CPU's vector registers, each with the same operations
and so the same bits as alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import attitude, earth
from ._kernels import strapdown as _kernels
from .imu import IMUData
from .kinematics import Reference


@dataclass
class NavSolution:
    """Navigation states along a run: ``t`` (m,), ``q_bn`` (m, 4), ``v_n`` (m, 3), ``lat, lon, h`` (m,)."""

    t: np.ndarray
    q_bn: np.ndarray
    v_n: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray


def mechanize(q0, v0, lat0, lon0, h0, imu: IMUData, t0=0.0, h_ref=None, out_every=1,
              prev_dtheta=None, prev_dv=None) -> NavSolution:
    """Free-inertial navigation from an initial state over all of ``imu``.

    Parameters
    ----------
    q0 : (4,) initial attitude ``q_bn``; v0 : (3,) ENU velocity (m/s);
    lat0, lon0, h0 : initial position (rad, rad, m)
    imu : IMUData
    t0 : time of the initial state (s)
    h_ref : (n + 1,), optional
        Height to hold after every step (the free vertical channel is
        unstable with a time constant of about ten minutes); ``None`` leaves
        it free.
    out_every : int
        Keep every ``out_every``-th state (memory).
    prev_dtheta, prev_dv : (3,), optional
        Increments of the sample before the first (coning and sculling terms).
    """
    if out_every < 1:
        raise ValueError(f"out_every: must be a positive integer, got {out_every!r}")
    n = len(imu)
    hold = h_ref is not None
    if hold and np.shape(h_ref) != (n + 1,):
        raise ValueError(f"h_ref: needs {n + 1} heights (one per state), got shape {np.shape(h_ref)}")
    z = np.zeros(3)
    Q, V, P = _kernels.mechanize(np.asarray(q0, float).copy(), np.asarray(v0, float).copy(),
                                np.array([lat0, lon0, h0], float), imu.dtheta, imu.dv, imu.dt,
                                z if prev_dtheta is None else np.asarray(prev_dtheta, float),
                                z if prev_dv is None else np.asarray(prev_dv, float),
                                np.asarray(h_ref, float) if hold else np.zeros(1), hold, int(out_every))
    t = t0 + imu.dt * out_every * np.arange(Q.shape[0])
    return NavSolution(t, Q, V, P[:, 0], P[:, 1], P[:, 2])


def propagate_batch(q, v, pos, prev_dtheta, prev_dv, dtheta, dv, dt, gyro_bias=None, accel_bias=None):
    """Propagate ``m`` navigation states together over a block of increments, in place.

    Parameters
    ----------
    q : (m, 4); v : (m, 3); pos : (m, 3) latitude, longitude, height
    prev_dtheta, prev_dv : (m, 3) each state's previous corrected increments
    dtheta, dv : (K, 3) measured increments of the block
    dt : sample interval (s)
    gyro_bias, accel_bias : (m, 3), optional
        Each state's sensor biases (rad/s, m/s^2), removed before each step.
    """
    m = q.shape[0]
    bg = np.zeros((m, 3)) if gyro_bias is None else np.ascontiguousarray(gyro_bias, dtype=float)
    ba = np.zeros((m, 3)) if accel_bias is None else np.ascontiguousarray(accel_bias, dtype=float)
    # one state (the EKF, the reduced UKF's mean) by the per-state kernel; a batch (the UKF's sigma points) with
    # the states in vector lanes: the same bits in a third of the time or less. Both on one thread: the sigma
    # points' chunks on two threads (one through a worker thread, or numba's parallel loop) ran slower than one
    # thread at every load measured (benchmarks/README.md)
    args = (q, v, pos, prev_dtheta, prev_dv, np.ascontiguousarray(dtheta), np.ascontiguousarray(dv), float(dt), bg, ba)
    if m == 1:
        _kernels.propagate_batch_serial(*args)
    else:
        _kernels.propagate_sigma(*args, 0, -(-m // _kernels.LANES))


def free_inertial_from_reference(ref: Reference, imu: IMUData, start: int = 0, stop: int | None = None,
                                 hold_height: bool = False, out_every: int = 1) -> NavSolution:
    """Free-inertial run over reference samples ``start..stop`` started from the reference state."""
    stop = len(ref) - 1 if stop is None else stop
    if not (0 <= start < stop <= len(ref) - 1):
        raise ValueError(f"start, stop: {start}, {stop} must satisfy 0 <= start < stop <= {len(ref) - 1}")
    window = IMUData(imu.t[start:stop], imu.dtheta[start:stop], imu.dv[start:stop], imu.dt)
    prev = (imu.dtheta[start - 1], imu.dv[start - 1]) if start > 0 else (None, None)
    return mechanize(ref.q_bn[start], ref.v_n[start], ref.lat[start], ref.lon[start], ref.h[start], window,
                     t0=ref.t[start], h_ref=ref.h[start:stop + 1] if hold_height else None, out_every=out_every,
                     prev_dtheta=prev[0], prev_dv=prev[1])


def solution_errors(ref: Reference, sol: NavSolution, start: int = 0, out_every: int = 1):
    """Errors of a navigation solution against the reference it started from.

    ``sol`` holds states at reference samples ``start + out_every * j``.
    Returns the position error ``(m, 3)`` as North, East, TVD (m, about the
    surface location) and the attitude error ``(m,)``: the angle of the
    rotation between the two attitudes (rad).
    """
    idx = start + out_every * np.arange(sol.t.size)
    if idx[-1] >= len(ref):
        raise ValueError(f"sol: {sol.t.size} states from sample {start} every {out_every} run past the reference")
    d = earth.local_from_geodetic(sol.lat, sol.lon, sol.h, ref.origin) - ref.pos_w[idx]
    att = attitude.attitude_angle_between(attitude.C_from_quat(sol.q_bn), ref.C_bn(idx))
    return d, att
