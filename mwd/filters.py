"""The 15-state unscented and extended Kalman filters (thesis §2.4, §5.2.6; Shin 2005).

State. The navigation state is carried in full - attitude quaternion
``q_bn``, ENU velocity, latitude/longitude/height, gyro and accelerometer
biases - and its uncertainty as a 15-element error vector, in this order
(:data:`STATE_NAMES`): position error East, North, Up (m); velocity error
ENU (m/s); attitude error ``phi`` in the navigation frame (rad); gyro
biases (rad/s) and accelerometer biases (m/s^2) in body axes.

Adding and subtracting attitudes (the filterpy ``residual_x`` /
``x_mean_fn`` / ``state_add`` roles): ``x [+] d`` rotates the attitude by
the navigation-frame rotation vector ``phi``, ``q' = q(phi) * q``; and
``x1 [-] x0`` is ``phi = rotvec(q1 * conj(q0))``; positions add in metres
through the radii of curvature. The mean of sigma points is taken as
``X_0 [+] sum_i W_i (X_i [-] X_0)``, exact to first order in the spread.

UKF. Sigma points and weights are filterpy's
(:class:`filterpy.kalman.MerweScaledSigmaPoints`). Each filter cycle all
31 sigma points are propagated together through the compiled
mechanization (:func:`mwd.strapdown.propagate_batch`), each with its own
sensor biases; measurement models are the nonlinear ones of §5.2.5.

EKF. The same measurements, the nominal state propagated by the same
mechanization, the covariance by the linearised error dynamics
(phi-angle model in ENU: Groves 2013 ch. 14, Shin 2005 ch. 2; of the
gravity couplings only the vertical one is kept) with the attitude-dependent
blocks evaluated at the attitude half-way through the cycle, and the
measurement matrices by central differences of the same measurement
functions at the estimate; errors are fed back after each update.

A covariance that stops being positive definite raises
:class:`FilterDivergence` naming the time and the update; nothing is
silently repaired.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import _fast, earth
from .aiding import Measurements, mcm_position_sigma
from .kinematics import DRILLING
from .strapdown import propagate_batch
from .survey import dogleg, direction_nev, ratio_factor

#: names of the 15 error states, in order
STATE_NAMES = ("pos_e", "pos_n", "pos_u", "vel_e", "vel_n", "vel_u", "att_e", "att_n", "att_u",
               "bg_x", "bg_y", "bg_z", "ba_x", "ba_y", "ba_z")
N_STATES = 15
POS, VEL, ATT, BG, BA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)


class FilterDivergence(RuntimeError):
    """The covariance lost positive definiteness; the message names the time and the update."""


@dataclass
class NavStates:
    """A batch of ``m`` full navigation states (m, ...), SI units."""

    q: np.ndarray
    v: np.ndarray
    pos: np.ndarray
    bg: np.ndarray
    ba: np.ndarray

    def copy(self):
        return NavStates(self.q.copy(), self.v.copy(), self.pos.copy(), self.bg.copy(), self.ba.copy())

    def take(self, i):
        return NavStates(self.q[i:i + 1].copy(), self.v[i:i + 1].copy(), self.pos[i:i + 1].copy(),
                         self.bg[i:i + 1].copy(), self.ba[i:i + 1].copy())

    def __len__(self):
        return self.q.shape[0]


def boxplus(x: NavStates, d) -> NavStates:
    """``x [+] d`` for a single state ``x`` (batch of 1) and error vectors ``d`` (m, 15)."""
    d = np.ascontiguousarray(np.atleast_2d(d), dtype=float)
    return NavStates(*_fast.boxplus_kernel(x.q[0], x.v[0], x.pos[0], x.bg[0], x.ba[0], d))


def boxminus(X: NavStates, x0: NavStates):
    """``X_i [-] x0`` (m, 15) for states ``X`` and a single state ``x0``."""
    return _fast.boxminus_kernel(X.q, X.v, X.pos, X.bg, X.ba, x0.q[0], x0.v[0], x0.pos[0], x0.bg[0], x0.ba[0])


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


# --------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class FilterConfig:
    """Process noise, initial uncertainty and the sigma-point scheme.

    ``q_*`` are noise densities: velocity (m/s/sqrt(s)), attitude
    (rad/sqrt(s)), gyro-bias random walk (rad/s/sqrt(s)), accelerometer-bias
    random walk (m/s^2/sqrt(s)), position (m/sqrt(s)). ``p0`` are initial
    standard deviations of the 15 states. ``alpha``, ``beta``, ``kappa``:
    Merwe's scaled sigma points.
    """

    q_pos: float = 1e-3
    q_vel: float = 2e-3
    q_att: float = 5e-4
    q_bg: float = 1e-7
    q_ba: float = 1e-5
    p0: tuple = (0.2, 0.2, 0.2, 0.01, 0.01, 0.01, 1e-3, 1e-3, 2e-2, 2e-5, 2e-5, 2e-5, 7.4e-3, 7.4e-3, 7.4e-3)
    alpha: float = 0.5
    beta: float = 2.0
    kappa: float = 0.0

    def Q(self, dt):
        """Process noise covariance over ``dt`` seconds (diagonal)."""
        q = np.repeat([self.q_pos, self.q_vel, self.q_att, self.q_bg, self.q_ba], 3) ** 2
        return np.diag(q * dt)


# --------------------------------------------------------------------------
# measurement models (nonlinear, batched over states)
# --------------------------------------------------------------------------

def _C(X):
    return _fast.dcm_batch(X.q)


def h_velocity_body(X):
    """Body-frame velocity ``C_nb v_n`` (m, 3), eqs. 5.7-5.8."""
    return np.einsum("nji,nj->ni", _C(X), X.v)


def h_speed(X):
    """Speed ``|v_n|`` (m, 1), eq. 5.5."""
    return np.linalg.norm(X.v, axis=1, keepdims=True)


def h_velocity_nav(X):
    """ENU velocity (m, 3), for the ZUPT (eq. 5.10)."""
    return X.v.copy()


@functools.lru_cache(maxsize=8)
def _origin_frame(origin):
    return earth.ecef_from_geodetic(origin.lat, origin.lon, origin.h), earth.C_en(origin.lat, origin.lon)


def h_position(X, origin):
    """North, East, TVD about the surface location (m, 3): :func:`mwd.earth.local_from_geodetic`, compiled."""
    r0, Cen = _origin_frame(origin)
    return _fast.local_nev_batch(np.ascontiguousarray(X.pos), r0, Cen)


def h_heading(X, bearing):
    """Azimuth of the tool axis, or (``bearing``) the bearing of body z from true north (m, 1), eq. 5.9."""
    inc, azi, tf = _fast.tool_angles_batch(X.q)
    return (np.mod(azi + tf, 2 * np.pi) if bearing else azi)[:, None]


def tool_inc_azi(x: NavStates):
    inc, azi, _ = _fast.tool_angles_batch(x.q)
    return float(inc[0]), float(azi[0])


@dataclass
class Update:
    """One stacked measurement: ``z`` (nz,), ``R`` (nz, nz), the model ``h(X) -> (m, nz)``, angle mask."""

    name: str
    z: np.ndarray
    R: np.ndarray
    h: object
    angles: np.ndarray


def velocity_sigmas(cfg):
    """Standard deviations (m/s) of the MD-based velocity update along and across the tool axis.

    Along: the MD reading noise differenced over one epoch (at least 2 mm/s); across: the
    lateral-velocity sigma; both with the drilling vibration's velocity added.
    """
    vib2 = cfg.vibration_velocity**2
    sig_long = math.sqrt(max(math.sqrt(2) * cfg.md_white * cfg.update_rate, 2e-3) ** 2 + vib2)
    sig_lat = math.sqrt(cfg.lateral_velocity_sigma**2 + vib2)
    return sig_long, sig_lat


def epoch_updates(meas: Measurements, j: int, x: NavStates, origin, cfg) -> list:
    """The updates available at epoch ``j`` for the current estimate ``x``."""
    ups = []
    drilling = meas.mode[j] == DRILLING
    md_ok = not meas.outage[j]
    if drilling:
        if md_ok:
            sig_long, sig_lat = velocity_sigmas(cfg)
            if cfg.velocity_form == "vector":
                R = np.diag([sig_lat**2, sig_long**2, sig_lat**2])
                ups.append(Update("velocity", np.array([0.0, meas.speed[j], 0.0]), R, h_velocity_body,
                                  np.zeros(3, bool)))
            else:
                ups.append(Update("velocity", np.array([meas.speed[j]]), np.array([[sig_long**2]]), h_speed,
                                  np.zeros(1, bool)))
            if cfg.cupt_while_drilling:
                # MCM from the last station with each state's own inclination and azimuth (§5.2.5,
                # method 2), written as the constraint pos(x) - MCM(x) = 0, so that the dependence
                # of the "measured" coordinates on the state's attitude is part of the model
                s = meas.station_id[j]
                inc1, azi1 = meas.station_inc[s], meas.station_azi[s]
                t1 = direction_nev(inc1, azi1)
                d_md = meas.md[j] - meas.station_md[s]
                p_s = meas.station_pos[s]
                inc2, azi2 = tool_inc_azi(x)
                beta = np.asarray(dogleg(inc1, azi1, inc2, azi2))
                sig = mcm_position_sigma(inc1, azi1, inc2, azi2, beta, cfg.md_sigma, cfg.position_floor)
                sig = np.sqrt(sig**2 + meas.station_sigma[s] ** 2)

                def h_cupt(X, t1=t1, d_md=d_md, p_s=p_s, inc1=inc1, azi1=azi1):
                    inc, azi, _ = _fast.tool_angles_batch(X.q)
                    b = dogleg(inc1, azi1, inc, azi)
                    mcm = p_s + 0.5 * d_md * ratio_factor(b)[:, None] * (t1 + direction_nev(inc, azi))
                    return h_position(X, origin) - mcm

                ups.append(Update("cupt", np.zeros(3), np.diag(sig**2), h_cupt, np.zeros(3, bool)))
    else:
        ups.append(Update("zupt", np.zeros(3), np.eye(3) * cfg.zupt_sigma**2, h_velocity_nav, np.zeros(3, bool)))
        s = np.nonzero(meas.station_epoch == j)[0]
        if s.size and md_ok:
            s = s[0]
            ups.append(Update("station", meas.station_pos[s], np.diag(meas.station_sigma[s] ** 2),
                              lambda X: h_position(X, origin), np.zeros(3, bool)))
        if cfg.heading_mode == "epoch":
            z_h, bearing = meas.epoch_heading[j], bool(meas.epoch_heading_is_bearing[j])
        else:
            s = np.nonzero(meas.heading_epoch == j)[0]
            z_h, bearing = (meas.heading[s[0]], bool(meas.heading_is_bearing[s[0]])) if s.size else (np.nan, False)
        if np.isfinite(z_h):
            ups.append(Update("heading", np.array([z_h]), np.array([[cfg.heading_sigma**2]]),
                              lambda X, b=bearing: h_heading(X, b), np.ones(1, bool)))
    return ups


def _stack(ups):
    z = np.concatenate([u.z for u in ups])
    n = z.size
    R = np.zeros((n, n))
    i = 0
    for u in ups:
        m = u.z.size
        R[i:i + m, i:i + m] = u.R
        i += m
    ang = np.concatenate([u.angles for u in ups])

    def h(X):
        return np.concatenate([u.h(X) for u in ups], axis=1)

    return z, R, h, ang, "+".join(u.name for u in ups)


# --------------------------------------------------------------------------
# the filters
# --------------------------------------------------------------------------

@dataclass
class Estimates:
    """Filter output at every epoch: states and standard deviations (SI)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    pos: np.ndarray
    bg: np.ndarray
    ba: np.ndarray
    sigma: np.ndarray
    updates: list = field(default_factory=list)


def _chol(P, t, what):
    # LAPACK passes NaN through without complaint: a covariance with NaN is not positive definite either
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        L = None
    if L is None or not np.all(np.isfinite(L)):
        raise FilterDivergence(f"covariance not positive definite at t = {t:.2f} s after {what}") from None
    return L


class UKF:
    """The thesis' 15-state UKF with the mechanization as its process model."""

    name = "ukf"

    def __init__(self, x0: NavStates, fcfg: FilterConfig):
        from filterpy.kalman import MerweScaledSigmaPoints

        self.x = x0.copy()
        self.P = np.diag(np.asarray(fcfg.p0, float) ** 2)
        self.cfg = fcfg
        self.points = MerweScaledSigmaPoints(N_STATES, alpha=fcfg.alpha, beta=fcfg.beta, kappa=fcfg.kappa,
                                             sqrt_method=lambda P: _chol(P, self.t, self.last).T)
        self.Wm, self.Wc = self.points.Wm, self.points.Wc
        self._lambda = fcfg.alpha**2 * (N_STATES + fcfg.kappa) - N_STATES
        self.t = 0.0
        self.last = "initialisation"

    def _sigma(self):
        # filterpy's MerweScaledSigmaPoints.sigma_points about a zero error, written out:
        # rows 0, +U_k, -U_k with U the upper Cholesky factor of (lambda + n) P
        n = N_STATES
        U = _chol((self._lambda + n) * self.P, self.t, self.last).T
        d = np.empty((2 * n + 1, n))
        d[0] = 0.0
        d[1:n + 1] = U
        d[n + 1:] = -U
        return d, boxplus(self.x, d)

    def _mean_cov(self, X):
        d0 = boxminus(X, X.take(0))
        mean_d = self.Wm @ d0
        xbar = boxplus(X.take(0), mean_d[None, :])
        r = boxminus(X, xbar)
        return xbar, r, (r * self.Wc[:, None]).T @ r

    def predict(self, dtheta, dv, dt, pdth, pdv, t):
        _, X = self._sigma()
        m = len(X)
        pth = np.tile(pdth, (m, 1))
        pv = np.tile(pdv, (m, 1))
        propagate_batch(X.q, X.v, X.pos, pth, pv, dtheta, dv, dt, X.bg, X.ba)
        self.x, _, P = self._mean_cov(X)
        self.P = P + self.cfg.Q(dt * dtheta.shape[0])
        self.P = 0.5 * (self.P + self.P.T)
        self.t = t
        self.last = "prediction"

    def update(self, ups, t):
        if not ups:
            return
        z, R, h, ang, name = _stack(ups)
        self.last = name
        d, X = self._sigma()
        dx, self.P = unscented_update(self.P, d, h(X), self.Wm, self.Wc, z, R, ang, t, name)
        self.x = boxplus(self.x, dx[None, :])
        # positive definiteness is checked by the Cholesky of the next sigma-point draw, which names this update


def unscented_update(P, d, Z, Wm, Wc, z, R, angles=None, t=0.0, name="update"):
    """The UKF measurement update on sigma-point deviations (Julier et al. 1995; Wan and van der Merwe 2000).

    Parameters
    ----------
    P : (n, n) prior covariance; d : (2n+1, n) sigma-point deviations from the prior mean;
    Z : (2n+1, m) the measurement model at the sigma points; Wm, Wc : weights;
    z : (m,) measurement; R : (m, m) its covariance;
    angles : (m,) bool, components that are angles (residuals wrapped to (-pi, pi]).

    Returns
    -------
    dx : (n,) the correction to add to the prior mean; P : (n, n) the posterior covariance.
    """
    ang = np.zeros(z.size, bool) if angles is None else np.asarray(angles, bool)
    zbar = Wm @ Z
    if ang.any():  # angles: mean of residuals about the first sigma point
        zbar[ang] = Z[0, ang] + Wm @ _wrap(Z[:, ang] - Z[0, ang])
    dz = Z - zbar
    dz[:, ang] = _wrap(dz[:, ang])
    Pzz = (dz * Wc[:, None]).T @ dz + R
    Pxz = (d * Wc[:, None]).T @ dz
    nu = z - zbar
    nu[ang] = _wrap(nu[ang])
    Lz = _chol(Pzz, t, name)
    K = np.linalg.solve(Lz.T, np.linalg.solve(Lz, Pxz.T)).T
    Pn = P - K @ Pzz @ K.T
    return K @ nu, 0.5 * (Pn + Pn.T)


class EKF:
    """15-state error-state EKF with the same measurements and mechanization."""

    name = "ekf"

    def __init__(self, x0: NavStates, fcfg: FilterConfig, coupling: str = "mid", compiled: bool = True):
        """``coupling``: the attitude that resolves the cycle's specific force and biases in F,
        ``"mid"`` (half-way through the cycle, the default) or ``"start"`` (the attitude at the start
        of the cycle: wrong by half a cycle's string rotation; kept to show what that costs).
        ``compiled``: :func:`run_filter` runs the whole loop in the compiled kernel of
        :mod:`mwd._ekf` (the same filter, step for step); ``False`` runs this class's Python
        :meth:`predict` and :meth:`update` at each epoch."""
        if coupling not in ("mid", "start"):
            raise ValueError(f"coupling: {coupling!r} must be 'mid' or 'start'")
        self.compiled = bool(compiled)
        self.x = x0.copy()
        self.P = np.diag(np.asarray(fcfg.p0, float) ** 2)
        self.cfg = fcfg
        self.coupling = coupling
        self.t = 0.0

    def F(self, C):
        """The error dynamics at the current position and velocity, body-to-nav DCM ``C`` for the bias terms."""
        lat, lon, h = self.x.pos[0]
        v = self.x.v[0]
        R_M, R_N = earth.radii_of_curvature(lat)
        w_ie = earth.earth_rate_n(lat)
        w_en = earth.transport_rate_n(lat, h, v)
        g = earth.normal_gravity(lat, h)
        F = np.zeros((N_STATES, N_STATES))
        F[POS, VEL] = np.eye(3)
        F[VEL, VEL] = -_skew(2 * w_ie + w_en)
        F[VEL, 2] = [0.0, 0.0, 2.0 * g / math.sqrt(R_M * R_N)]
        F[ATT, ATT] = -_skew(w_ie + w_en)
        F[ATT, VEL] = -np.array([[0.0, -1.0 / (R_M + h), 0.0], [1.0 / (R_N + h), 0.0, 0.0],
                                 [math.tan(lat) / (R_N + h), 0.0, 0.0]])
        F[ATT, BG] = -C
        F[VEL, BA] = -C
        return F

    def predict(self, dtheta, dv, dt, pdth, pdv, t):
        T = dt * dtheta.shape[0]
        x = self.x
        q_start = x.q[0].copy()
        propagate_batch(x.q, x.v, x.pos, pdth[None, :].copy(), pdv[None, :].copy(), dtheta, dv, dt, x.bg, x.ba)
        # the cycle's attitude for the couplings: half-way between start and end. With the string
        # turning 10 deg/s the attitude at the start of a 1 s cycle would resolve the mean specific
        # force (and the biases) about 5 deg off, i.e. ~0.5 m/s^2 of false horizontal force
        q_end = x.q[0]
        q_mid = q_start + (q_end if q_start @ q_end >= 0 else -q_end) if self.coupling == "mid" else q_start
        C = _fast.dcm_batch((q_mid / np.linalg.norm(q_mid))[None, :])[0]
        F = self.F(C)
        F[VEL, ATT] = -_skew(C @ (dv.sum(axis=0) / T - x.ba[0]))
        Phi = np.eye(N_STATES) + F * T + 0.5 * (F @ F) * T * T
        self.P = Phi @ self.P @ Phi.T + self.cfg.Q(T)
        self.P = 0.5 * (self.P + self.P.T)
        self.t = t

    def update(self, ups, t):
        if not ups:
            return
        z, R, h, ang, name = _stack(ups)
        eps = _JAC_STEP
        X = boxplus(self.x, _JAC_DELTAS)
        Z = h(X)
        z0 = Z[0]
        dZ = Z[1:1 + N_STATES] - Z[1 + N_STATES:]
        dZ[:, ang] = _wrap(dZ[:, ang])
        H = (dZ / (2 * eps[:, None])).T
        nu = z - z0
        nu[ang] = _wrap(nu[ang])
        S = H @ self.P @ H.T + R
        Ls = _chol(S, t, name)
        K = np.linalg.solve(Ls.T, np.linalg.solve(Ls, H @ self.P)).T
        self.x = boxplus(self.x, (K @ nu)[None, :])
        I_KH = np.eye(N_STATES) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form
        self.P = 0.5 * (self.P + self.P.T)
        _chol(self.P, t, name)


#: central-difference steps of the EKF's measurement Jacobians, per state (m, m/s, rad, rad/s, m/s^2)
_JAC_STEP = np.r_[[1e-3] * 3, [1e-4] * 3, [1e-6] * 3, [1e-9] * 3, [1e-7] * 3]
_JAC_DELTAS = np.vstack([np.zeros((1, N_STATES)), np.diag(_JAC_STEP), -np.diag(_JAC_STEP)])


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def run_filter(filt, imu, meas: Measurements, origin, k_start: int, progress=None) -> Estimates:
    """Run ``filt`` (UKF or EKF) from IMU sample ``k_start`` through every epoch of ``meas``.

    The filter cycle is the measurement epoch: propagate over the IMU samples
    since the last epoch, then apply the updates of the epoch stacked into
    one measurement.
    """
    if isinstance(filt, EKF) and filt.compiled:
        return _run_ekf_compiled(filt, imu, meas, origin, k_start, progress)
    acfg = meas.config
    epochs = np.nonzero(meas.k > k_start)[0]
    n = epochs.size
    out_q = np.empty((n, 4))
    out_v = np.empty((n, 3))
    out_p = np.empty((n, 3))
    out_bg = np.empty((n, 3))
    out_ba = np.empty((n, 3))
    out_s = np.empty((n, N_STATES))
    k_prev = k_start
    counts = {}
    for i, j in enumerate(epochs):
        k = meas.k[j]
        # increments k_prev .. k-1 take the state from sample k_prev to sample k
        pd = (imu.dtheta[k_prev - 1], imu.dv[k_prev - 1]) if k_prev > 0 else (np.zeros(3), np.zeros(3))
        filt.predict(imu.dtheta[k_prev:k], imu.dv[k_prev:k], imu.dt, pd[0], pd[1], meas.t[j])
        ups = epoch_updates(meas, j, filt.x, origin, acfg)
        for u in ups:
            counts[u.name] = counts.get(u.name, 0) + 1
        filt.update(ups, meas.t[j])
        x = filt.x
        out_q[i], out_v[i], out_p[i], out_bg[i], out_ba[i] = x.q[0], x.v[0], x.pos[0], x.bg[0], x.ba[0]
        out_s[i] = np.sqrt(np.diag(filt.P))
        k_prev = k
        if progress is not None:
            progress(i + 1, n)
    return Estimates(meas.t[epochs], out_q, out_v, out_p, out_bg, out_ba, out_s, [counts])


def _epoch_tables(meas: Measurements, epochs):
    """Per-epoch station-fix index and heading (with its bearing flag), as :func:`epoch_updates` picks them."""
    cfg = meas.config
    n = meas.t.size
    fix = np.full(n, -1, np.int64)
    for s in range(meas.station_epoch.size - 1, -1, -1):  # the first station of an epoch wins
        if meas.station_epoch[s] >= 0:
            fix[meas.station_epoch[s]] = s
    fix[meas.outage] = -1
    if cfg.heading_mode == "epoch":
        head = np.asarray(meas.epoch_heading, float).copy()
        bear = np.asarray(meas.epoch_heading_is_bearing, bool).copy()
    else:
        head = np.full(n, np.nan)
        bear = np.zeros(n, bool)
        for s in range(meas.heading_epoch.size - 1, -1, -1):
            if meas.heading_epoch[s] >= 0:
                head[meas.heading_epoch[s]] = meas.heading[s]
                bear[meas.heading_epoch[s]] = meas.heading_is_bearing[s]
    return fix[epochs], head[epochs], bear[epochs]


#: epochs per call of the compiled EKF loop (the progress callback runs between calls)
EKF_CHUNK = 2000


def _run_ekf_compiled(filt, imu, meas: Measurements, origin, k_start, progress):
    from . import _ekf

    cfg = meas.config
    fc = filt.cfg
    epochs = np.nonzero(meas.k > k_start)[0]
    n = epochs.size
    fix, head, bear = _epoch_tables(meas, epochs)
    sig_long, sig_lat = velocity_sigmas(cfg)
    qdiag = np.repeat([fc.q_pos, fc.q_vel, fc.q_att, fc.q_bg, fc.q_ba], 3) ** 2
    r0 = earth.ecef_from_geodetic(origin.lat, origin.lon, origin.h)
    Cen = earth.C_en(origin.lat, origin.lon)
    out = [np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
           np.empty((n, N_STATES))]
    counts = np.zeros(len(_ekf.KINDS), np.int64)
    x = filt.x
    drilling = (meas.mode == DRILLING)[epochs]
    md_ok = ~meas.outage[epochs]
    k_prev = k_start
    for a in range(0, n, EKF_CHUNK):
        b = min(a + EKF_CHUNK, n)
        sl = slice(a, b)
        j_bad, _stage = _ekf.ekf_run(
            x.q, x.v, x.pos, x.bg, x.ba, filt.P, imu.dtheta, imu.dv, float(imu.dt), int(k_prev),
            meas.k[epochs[sl]].astype(np.int64), drilling[sl], md_ok[sl], meas.speed[epochs[sl]],
            meas.md[epochs[sl]], meas.station_id[epochs[sl]].astype(np.int64), fix[sl], head[sl], bear[sl],
            meas.station_md, meas.station_pos, meas.station_sigma, meas.station_inc, meas.station_azi,
            cfg.velocity_form == "vector", bool(cfg.cupt_while_drilling), sig_long, sig_lat, cfg.zupt_sigma,
            cfg.heading_sigma, cfg.md_sigma, cfg.position_floor, qdiag, _JAC_DELTAS, _JAC_STEP, r0, Cen,
            filt.coupling == "mid", *(o[sl] for o in out), counts)
        if j_bad >= 0:
            j = epochs[a + j_bad]
            names = "+".join(u.name for u in epoch_updates(meas, j, x, origin, cfg))
            raise FilterDivergence(f"covariance not positive definite at t = {meas.t[j]:.2f} s after {names}")
        k_prev = meas.k[epochs[b - 1]]
        filt.t = meas.t[epochs[b - 1]]
        if progress is not None:
            progress(b, n)
    names = {k: int(c) for k, c in zip(_ekf.KINDS, counts) if c}
    return Estimates(meas.t[epochs], *out, [names])
