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
(:class:`filterpy.kalman.MerweScaledSigmaPoints`), written out. Each
filter cycle all 31 sigma points are propagated together through the
compiled mechanization (:func:`mwd.strapdown.propagate_batch`), each with
its own sensor biases; measurement models are the nonlinear ones of §5.2.5,
from the registry of :mod:`mwd.updates`.

EKF. The same measurements, the nominal state propagated by the same
mechanization, the covariance by the linearised error dynamics
(phi-angle model in ENU: Groves 2013 ch. 14, Shin 2005 ch. 2; of the
gravity couplings only the vertical one is kept) with the attitude-dependent
blocks evaluated at the attitude half-way through the cycle, and the
measurement matrices by central differences of the same measurement
functions at the estimate; errors are fed back after each update.

Augmented states. Both filters (and the compiled EKF loop) can carry ``A``
further additive error states after the 15 (:class:`Augmentation`), each a
first-order Gauss-Markov error of its own standard deviation and correlation
time (an infinite one: a random constant) that the update kinds see
linearly, ``z = h(x) + G a``, through a sensitivity table ``G`` (n, K,
MAX_ROWS, A) per epoch and kind; a state can be reset at given epochs (its
transition factor 0 there: a new, independent value). Three users:

* ``FilterConfig.md_error_state``: the rig's MD error, a Gauss-Markov error
  of the aiding's ``md_sigma`` and ``md_corr_time`` in the station, CUPT and
  velocity models (:func:`mwd.updates.md_state_table`); :attr:`Estimates.md`
  and :attr:`Estimates.md_sigma` report it;
* ``FilterConfig.interference_state``: the magnetometers' additive error in
  body axes (the drill string's interference and the magnetometer biases,
  nT), a random constant per bottom-hole assembly, in the heading updates
  through the heading's gradient with respect to the readings
  (:func:`mwd.interference.interference_state_table`);
* ``FilterConfig.heading_bias_state``: the error the magnetometer headings
  of one stop share, a random constant new at each stop, in the stationary
  heading updates (:func:`mwd.updates.heading_bias_table`).

They can be on together (the MD error first, the heading bias last);
:attr:`Estimates.aug` holds every augmented state, ``sigma`` keeps the 15
navigation states.

A covariance that stops being positive definite raises
:class:`FilterDivergence` naming the time and the update; nothing is
silently repaired.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _ekf, attitude, earth, survey_mode
from ._kernels.filters import boxminus_kernel, boxplus_kernel, dcm_batch, sigma_mean, sigma_points
from ._kernels.filters import tool_angles_batch
from .aiding import Measurements
from .smoother import ForwardMoments, cross_covariance
from .strapdown import propagate_batch
from .units import wrap_pi
from .updates import (KIND_NAMES, MAX_ROWS, N_KINDS, compiled_images, heading_bias_table, md_state_table,
                      origin_frame, stacked_at, tabulate, updates_at)

#: names of the 15 error states, in order
STATE_NAMES = ("pos_e", "pos_n", "pos_u", "vel_e", "vel_n", "vel_u", "att_e", "att_n", "att_u",
               "bg_x", "bg_y", "bg_z", "ba_x", "ba_y", "ba_z")
N_STATES = 15
POS, VEL, ATT, BG, BA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
#: the name of the MD error state
MD_STATE = "md"
#: the names of the interference states, body x, y (the tool axis), z
INTERFERENCE_STATES = ("interference_x", "interference_y", "interference_z")
#: the name of the heading-bias state (``FilterConfig.heading_bias_state``)
HEADING_BIAS_STATE = "heading_bias"
#: ``FilterConfig.interference_state``: the body axes each choice carries
INTERFERENCE_AXES = {"off": (), "axial": (1,), "body": (0, 1, 2)}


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

    @classmethod
    def from_attitude(cls, inc, azi, tf, lat, lon, h, v_n=(0.0, 0.0, 0.0)) -> "NavStates":
        """One state (a batch of 1) of a tool at this attitude, position and velocity, with zero sensor biases.

        Parameters
        ----------
        inc, azi, tf : float
            Inclination, azimuth and gravity toolface (rad), by the rules of
            :func:`mwd.attitude.C_bn_from_inc_azi_tf`.
        lat, lon, h : float
            Geodetic latitude and longitude (rad) and ellipsoidal height (m).
        v_n : (3,) array_like
            Velocity in ENU navigation axes (m/s).

        Returns
        -------
        NavStates
            ``q`` (1, 4), ``v`` (1, 3), ``pos`` (1, 3) as (lat, lon, h), ``bg`` and ``ba`` (1, 3) zeros.
        """
        q = attitude.quat_from_inc_azi_tf(inc, azi, tf)[None, :]
        v = np.array([v_n], dtype=float)
        if v.shape != (1, 3):
            raise ValueError(f"v_n: must be three numbers (East, North, Up, m/s), got {v_n!r}")
        pos = np.array([[lat, lon, h]], dtype=float)
        return cls(q, v, pos, np.zeros((1, 3)), np.zeros((1, 3)))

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
    return NavStates(*boxplus_kernel(x.q[0], x.v[0], x.pos[0], x.bg[0], x.ba[0], d))


def boxminus(X: NavStates, x0: NavStates):
    """``X_i [-] x0`` (m, 15) for states ``X`` and a single state ``x0``."""
    return boxminus_kernel(X.q, X.v, X.pos, X.bg, X.ba, x0.q[0], x0.v[0], x0.pos[0], x0.bg[0], x0.ba[0])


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
    #: the MD error in the reported position covariance (:func:`consider_md_error`): ``"off"``, ``"add"`` its
    #: variance along the tool axis, or ``"floor"`` the along-hole variance at no less than it
    consider_md_error: str = "off"
    #: carry the rig's MD error as a 16th state (:func:`mwd.updates.md_state_table`): a Gauss-Markov error
    #: of the aiding's ``md_sigma`` and ``md_corr_time`` in the station, CUPT and velocity models
    md_error_state: bool = False
    #: carry the magnetometers' additive error in body axes as random-constant states, one value per bottom-hole
    #: assembly, in the heading updates (:func:`mwd.interference.interference_state_table`): ``"off"``,
    #: ``"axial"`` (along the tool axis: the axial interference and the axial bias) or ``"body"`` (all three)
    interference_state: str = "off"
    #: prior standard deviation of each interference state (nT)
    interference_sigma: float = 500.0
    #: carry the error the magnetometer headings of one stop share as a random-constant state, new at each stop,
    #: in the stationary heading updates (:func:`mwd.updates.heading_bias_table`)
    heading_bias_state: bool = False
    #: with ``heading_bias_state``: the white noise of an epoch's averaged readings (standard deviations per axis:
    #: magnetometers in nT, accelerometers in m/s^2), all the heading updates keep as their own noise
    heading_white: tuple = (0.0, 0.0)
    #: add the variance of the vibration velocity's slow remainder, which the vibrating velocity truth carries and
    #: no aiding sees, to the velocity covariance reported at rest
    #: (:func:`mwd.consistency.consider_vibration_remainder`)
    consider_vibration: bool = False

    def __post_init__(self):
        if not isinstance(self.md_error_state, bool):
            raise ValueError(f"md_error_state: {self.md_error_state!r} must be true or false")
        if self.interference_state not in INTERFERENCE_AXES:
            raise ValueError(f"interference_state: {self.interference_state!r} must be one of "
                             f"{', '.join(map(repr, INTERFERENCE_AXES))}")
        s = self.interference_sigma
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (math.isfinite(s) and s > 0):
            raise ValueError(f"interference_sigma: {s!r} nT must be a positive number")
        if not isinstance(self.consider_vibration, bool):
            raise ValueError(f"consider_vibration: {self.consider_vibration!r} must be true or false")
        if not isinstance(self.heading_bias_state, bool):
            raise ValueError(f"heading_bias_state: {self.heading_bias_state!r} must be true or false")
        if len(self.heading_white) != 2 or not all(math.isfinite(w) and w >= 0 for w in self.heading_white):
            raise ValueError(f"heading_white: {self.heading_white!r} must be two standard deviations (nT, m/s^2), "
                             "not negative")
        if self.md_error_state and self.consider_md_error != "off":
            raise ValueError(f"md_error_state: with consider_md_error {self.consider_md_error!r} the MD error "
                             "would count twice; set consider_md_error off")

    def Q(self, dt):
        """Process noise covariance over ``dt`` seconds (diagonal)."""
        q = np.repeat([self.q_pos, self.q_vel, self.q_att, self.q_bg, self.q_ba], 3) ** 2
        return np.diag(q * dt)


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
    #: (n, K) NIS of each update kind (:data:`mwd.updates.KIND_NAMES`) at each epoch, NaN where it had none
    nis: np.ndarray | None = None
    #: (n, 15, 15) covariance after each epoch's update, when :func:`run_filter` was asked for it
    cov: np.ndarray | None = None
    #: (n, K) updates of each kind that the innovation gate rejected (:func:`run_filter` with ``gate``)
    rejected: np.ndarray | None = None
    #: what the smoother needs (:class:`mwd.smoother.ForwardMoments`), when :func:`run_filter` was asked for it
    moments: object = None
    #: (n,) the MD error state's estimate (m), with ``FilterConfig.md_error_state``
    md: np.ndarray | None = None
    #: (n,) its standard deviation (m)
    md_sigma: np.ndarray | None = None
    #: the names of the augmented states (:class:`Augmentation`), in the order of ``aug`` and the covariance
    aug_names: tuple = ()
    #: (n, A) the augmented states' estimates after each epoch (m for the MD error, nT for the interference)
    aug: np.ndarray | None = None
    #: (n, A) their standard deviations
    aug_sigma: np.ndarray | None = None

    def augmented(self, name):
        """The estimate (n,) and standard deviation (n,) of the augmented state ``name``; ValueError if the
        filter did not carry it."""
        if name not in self.aug_names:
            have = ", ".join(self.aug_names) or "none"
            raise ValueError(f"augmented state: {name!r} is not among this run's ({have})")
        i = self.aug_names.index(name)
        return self.aug[:, i], self.aug_sigma[:, i]


def _lapack_gufuncs():
    """NumPy's LAPACK gufuncs, which ``np.linalg.cholesky`` and ``np.linalg.solve`` call (NumPy 2), or None."""
    try:
        from numpy.linalg import _umath_linalg
    except ImportError:
        return None
    ok = int(np.__version__.split(".")[0]) >= 2 and all(hasattr(_umath_linalg, f)
                                                           for f in ("cholesky_lo", "solve", "solve1"))
    return _umath_linalg if ok else None


_LAPACK = _lapack_gufuncs()


def _raise_singular(err, flag):
    raise np.linalg.LinAlgError("Singular matrix")


def _raise_not_pd(err, flag):
    raise np.linalg.LinAlgError("Matrix is not positive definite")


def _error_states():
    """NumPy's floating-point error state variable and the two states ``np.linalg.solve`` and
    ``np.linalg.cholesky`` set around their gufunc (made once: ``np.errstate`` makes them at every call,
    which costs more than a 15 x 15 Cholesky), or None."""
    try:
        from numpy._core._ufunc_config import _extobj_contextvar, _make_extobj

        kw = dict(invalid="call", over="ignore", divide="ignore", under="ignore")
        return _extobj_contextvar, _make_extobj(call=_raise_singular, **kw), _make_extobj(call=_raise_not_pd, **kw)
    except (ImportError, TypeError):
        return None


_ERR_STATES = _error_states() if _LAPACK is not None else None


def _solve(a, b):
    """``np.linalg.solve(a, b)`` of float64 arrays ``a`` (m, m) and ``b`` (m,) or (m, k): NumPy's own LAPACK call
    (its gufunc, under the floating-point error state ``np.linalg.solve`` sets) without the wrapper's checks
    of types and shapes, which cost more than the solve at these sizes."""
    if _ERR_STATES is None:
        return np.linalg.solve(a, b)
    var, singular, _ = _ERR_STATES
    token = var.set(singular)
    try:
        return (_LAPACK.solve1 if b.ndim == 1 else _LAPACK.solve)(a, b, signature="dd->d")
    finally:
        var.reset(token)


def _cholesky(P):
    """NumPy's lower Cholesky factor of ``P`` (float64, (n, n)), None where LAPACK finds it not positive definite
    (``np.linalg.cholesky``'s own LAPACK call, as in :func:`_solve`)."""
    try:
        if _ERR_STATES is None:
            return np.linalg.cholesky(P)
        var, _, not_pd = _ERR_STATES
        token = var.set(not_pd)
        try:
            return _LAPACK.cholesky_lo(P, signature="d->d")
        finally:
            var.reset(token)
    except np.linalg.LinAlgError:
        return None


def _sigma_scale(n, alpha, kappa):
    """``n + lambda`` of Merwe's scaled sigma points, ``lambda = alpha^2 (n + kappa) - n``."""
    lambda_ = alpha**2 * (n + kappa) - n
    return lambda_ + n


def _chol(P, t, what):
    # LAPACK passes NaN through without complaint: a covariance with NaN is not positive definite either
    L = _cholesky(P)
    if L is None or not np.all(np.isfinite(L)):
        raise FilterDivergence(f"covariance not positive definite at t = {t:.2f} s after {what}") from None
    return L


def merwe_weights(n, alpha, beta, kappa):
    """Mean and covariance weights ``Wm``, ``Wc`` (2n+1,) of Merwe's scaled sigma points.

    filterpy's :class:`filterpy.kalman.MerweScaledSigmaPoints` weights, written out: with
    ``lambda = alpha^2 (n + kappa) - n``, ``W_i = 1 / (2 (n + lambda))`` for ``i > 0``,
    ``Wm_0 = lambda / (n + lambda)`` and ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``.
    """
    lambda_ = alpha**2 * (n + kappa) - n
    c = .5 / (n + lambda_)
    Wc = np.full(2 * n + 1, c)
    Wm = np.full(2 * n + 1, c)
    Wc[0] = lambda_ / (n + lambda_) + (1 - alpha**2 + beta)
    Wm[0] = lambda_ / (n + lambda_)
    return Wm, Wc


class Augmentation:
    """The additive states a filter carries after its 15 (the MD error, the interference): ``A`` of them.

    Attributes
    ----------
    names : tuple of str
        One name per state, in the order of the covariance (rows 15 ...).
    x : (A,) array
        The estimates (units of each state: m, nT).
    sigma : (A,) array
        Standard deviations: the prior, and the steady state of a Gauss-Markov state.
    tau : (A,) array
        Correlation times (s); ``inf`` for a random constant.

    Over a filter cycle of ``T`` s each state is multiplied by its factor
    ``a = exp(-T / tau)`` (1 for a random constant; 0 at a reset: a new value,
    independent of the old) and driven by the noise ``sigma^2 (1 - a^2)``
    (Brown and Hwang 2012, §2.9); the navigation states do not see them in
    the dynamics. An update of rows ``G`` (nz, A) sees them as ``G a``.
    """

    def __init__(self):
        self.names = ()
        self.x = np.zeros(0)
        self.sigma = np.zeros(0)
        self.tau = np.zeros(0)

    def __len__(self):
        return len(self.names)

    def index(self, name):
        """Position of ``name`` among the states (None if it is not one)."""
        return self.names.index(name) if name in self.names else None

    def factors(self, T, reset=None):
        """The transition factors (A,) over a cycle of ``T`` s (``reset`` (A,) bool: 0 where set)."""
        a = np.array([math.exp(-T / t) for t in self.tau])
        if reset is not None:
            a[np.asarray(reset, bool)] = 0.0
        return a

    def transition(self, Phi, a):
        """The transition ``Phi`` (15, 15) with the factors ``a`` (A,) on the diagonal: (15 + A, 15 + A)."""
        n = N_STATES + len(a)
        out = np.zeros((n, n))
        out[:N_STATES, :N_STATES] = Phi
        out[range(N_STATES, n), range(N_STATES, n)] = a
        return out

    def noise(self, Q, a):
        """The process noise ``Q`` (15, 15) with the states' over the cycle, ``sigma^2 (1 - a^2)``."""
        n = N_STATES + len(a)
        out = np.zeros((n, n))
        out[:N_STATES, :N_STATES] = Q
        for k in range(len(a)):
            out[N_STATES + k, N_STATES + k] = self.sigma[k] ** 2 * (1.0 - a[k] * a[k])
        return out


def _augment(filt, names, sigma, tau):
    """Append the states ``names`` to ``filt`` (zero, standard deviations ``sigma``, correlation times ``tau``)."""
    names = tuple(names)
    sigma = np.asarray(sigma, dtype=float).reshape(-1)
    tau = np.asarray(tau, dtype=float).reshape(-1)
    if not (len(names) == sigma.size == tau.size) or not len(names):
        raise ValueError(f"{filt.name}: augmented states {names!r} need one sigma and one correlation time each")
    for name in names:
        if name in filt.aug.names:
            what = "the MD error state" if name == MD_STATE else f"the state {name!r}"
            raise ValueError(f"{filt.name}: {what} is already there")
    if not (np.all(sigma > 0) and np.all(tau > 0)) or np.isnan(tau).any():
        raise ValueError(f"{filt.name}: augmented states {names!r}: sigma {sigma.tolist()} and correlation time "
                         f"{tau.tolist()} s must be positive")
    n0 = filt.P.shape[0]
    P = np.zeros((n0 + len(names), n0 + len(names)))
    P[:n0, :n0] = filt.P
    P[range(n0, P.shape[0]), range(n0, P.shape[0])] = sigma ** 2
    a = filt.aug
    filt.P = P
    a.names, a.x = a.names + names, np.r_[a.x, np.zeros(len(names))]
    a.sigma, a.tau = np.r_[a.sigma, sigma], np.r_[a.tau, tau]


def _check_md(sigma, tau):
    if not (sigma > 0 and tau > 0):
        raise ValueError(f"md_error_state: the MD error's sigma {sigma!r} m and correlation time {tau!r} s "
                         "must be positive")


def _aug_rows(rows):
    """Stacked sensitivity rows (nz, A) from one array per update ((nz_u, A), or (nz_u,) for one state)."""
    return np.concatenate([np.asarray(r, dtype=float).reshape(len(r), -1) for r in rows])


class _Augmented:
    """What :class:`UKF` and :class:`EKF` share about their augmented states."""

    def augment(self, names, sigma, tau):
        """Add the additive states ``names`` (zero), of standard deviations ``sigma`` and correlation times
        ``tau`` (s, ``inf``: a random constant), after those already there (:class:`Augmentation`)."""
        _augment(self, names, sigma, tau)

    def augment_md(self, sigma, tau):
        """Add the MD error state (m): zero, of standard deviation ``sigma`` (m), correlation time ``tau`` (s).

        Its transition over a cycle of ``T`` s is ``exp(-T / tau)``, its driving noise
        ``sigma^2 (1 - exp(-2 T / tau))``, and it enters the MD-based updates by their
        sensitivities ``g`` (:func:`mwd.updates.md_state_table`) as a column of ``H``."""
        _check_md(sigma, tau)
        self.augment((MD_STATE,), [sigma], [tau])

    @property
    def md(self):
        """The MD error state's estimate (m), None without it."""
        i = self.aug.index(MD_STATE)
        return None if i is None else float(self.aug.x[i])

    @md.setter
    def md(self, value):
        i = self.aug.index(MD_STATE)
        if i is None:
            raise ValueError(f"{self.name}: no MD error state to set (augment_md first)")
        self.aug.x[i] = value


class UKF(_Augmented):
    """The thesis' 15-state UKF with the mechanization as its process model.

    With augmented states (:meth:`augment`, ``augment_md``; run by :func:`run_filter` for
    ``FilterConfig.md_error_state`` and ``interference_state``) each sigma point carries its own
    value of each, multiplied by the state's transition factor in the prediction and added
    through the models' sensitivities ``G`` in the updates.
    """

    name = "ukf"
    #: keep the cross-covariance of each prediction in ``link`` (for the smoother)
    keep_link = False

    def __init__(self, x0: NavStates, fcfg: FilterConfig):
        self.x = x0.copy()
        self.P = np.diag(np.asarray(fcfg.p0, float) ** 2)
        self.cfg = fcfg
        self.Wm, self.Wc = merwe_weights(N_STATES, fcfg.alpha, fcfg.beta, fcfg.kappa)
        self.t = 0.0
        self.last = "initialisation"
        self.innovation = None
        self.aug = Augmentation()
        self._q_cfg, self._q_cache = None, {}

    def augment(self, names, sigma, tau):
        super().augment(names, sigma, tau)
        self.Wm, self.Wc = merwe_weights(N_STATES + len(self.aug), self.cfg.alpha, self.cfg.beta, self.cfg.kappa)

    def _sigma(self):
        # sigma_deviations and boxplus in one compiled pass (the same arithmetic)
        x, P = self.x, self.P
        L = _cholesky(_sigma_scale(P.shape[0], self.cfg.alpha, self.cfg.kappa) * P)
        ok, d, q, v, pos, bg, ba = (False,) * 7 if L is None else sigma_points(x.q[0], x.v[0], x.pos[0], x.bg[0],
                                                                                  x.ba[0], L)
        if not ok:
            raise FilterDivergence(f"covariance not positive definite at t = {self.t:.2f} s after {self.last}")
        return d, NavStates(q, v, pos, bg, ba)

    def _Q(self, T):
        """``cfg.Q(T)``, computed once per cycle length."""
        if self._q_cfg is not self.cfg:
            self._q_cfg, self._q_cache = self.cfg, {}
        Q = self._q_cache.get(T)
        if Q is None:
            Q = self._q_cache[T] = self.cfg.Q(T)
        return Q

    def _mean_cov(self, X, aug=None):
        if aug is None:  # the [-], mean and [+] of the branch below, the [+] and [-] around the mean compiled
            d0 = boxminus_kernel(X.q, X.v, X.pos, X.bg, X.ba, X.q[0], X.v[0], X.pos[0], X.bg[0], X.ba[0])
            mean_d = self.Wm @ d0
            xq, xv, xpos, xbg, xba, r, rw = sigma_mean(X.q, X.v, X.pos, X.bg, X.ba, mean_d[None, :], self.Wc)
            return NavStates(xq, xv, xpos, xbg, xba), r, rw.T @ r
        d0 = boxminus(X, X.take(0))
        if aug is not None:
            d0 = np.column_stack([d0, aug - aug[0]])
        mean_d = self.Wm @ d0
        xbar = boxplus(X.take(0), mean_d[None, :])
        r = boxminus(X, xbar)
        if aug is not None:
            self.aug.x = aug[0] + mean_d[N_STATES:]
            r = np.column_stack([r, aug - self.aug.x])
        return xbar, r, (r * self.Wc[:, None]).T @ r

    def predict(self, dtheta, dv, dt, pdth, pdv, t, reset=None):
        """Propagate over the increments; ``reset`` (A,) bool: the augmented states that start anew here."""
        d, X = self._sigma()
        m = len(X)
        pth = np.empty((m, 3))
        pth[:] = pdth
        pv = np.empty((m, 3))
        pv[:] = pdv
        propagate_batch(X.q, X.v, X.pos, pth, pv, dtheta, dv, dt, X.bg, X.ba)
        T = dt * dtheta.shape[0]
        if not len(self.aug):
            self.x, r, P = self._mean_cov(X)
        else:
            a = self.aug.factors(T, reset)
            self.x, r, P = self._mean_cov(X, a * (self.aug.x + d[:, N_STATES:]))
        if self.keep_link:
            self.link = cross_covariance(d, r, self.Wc)
        if not len(self.aug):
            self.P = P + self._Q(T)
        else:
            self.P = P + self.aug.noise(self._Q(T), a)
        self.P = 0.5 * (self.P + self.P.T)
        self.t = t
        self.last = "prediction"

    def _images(self, h, d, X, G):
        Z = h(X)
        if len(self.aug):
            Z = Z + (self.aug.x + d[:, N_STATES:]) @ G.T
        return Z

    def prior_nis(self, ups, aug_rows=None):
        """The NIS each update of ``ups`` would have on its own, before any of them is applied
        (``aug_rows``: each update's sensitivities (rows, A) to the augmented states, when there are any)."""
        d, X = self._sigma()
        out = []
        for i, u in enumerate(ups):
            Z = self._images(u.h, d, X, None if aug_rows is None else _aug_rows([aug_rows[i]]))
            zbar = self.Wm @ Z
            if u.angles.any():
                zbar[u.angles] = Z[0, u.angles] + self.Wm @ wrap_pi(Z[:, u.angles] - Z[0, u.angles])
            dz = Z - zbar
            dz[:, u.angles] = wrap_pi(dz[:, u.angles])
            nu = u.z - zbar
            nu[u.angles] = wrap_pi(nu[u.angles])
            out.append(float(nu @ np.linalg.solve((dz * self.Wc[:, None]).T @ dz + u.R, nu)))
        return out

    def update(self, ups, t, aug_rows=None):
        """Apply the updates ``ups`` stacked (``aug_rows``: their sensitivities to the augmented states)."""
        if not ups:
            return
        z, R, h, ang, name = _stack(ups)
        self.update_stacked(z, R, h, ang, name, t, None if aug_rows is None else _aug_rows(aug_rows))

    def update_stacked(self, z, R, h, ang, name, t, G=None):
        """Apply one stacked measurement: ``z`` (m,), ``R`` (m, m), the model ``h(X) -> (2n+1, m)``, the angle
        rows ``ang`` (m,) bool, the name of the stack and ``G`` (m, A) its sensitivities to the augmented states."""
        self.last = name
        d, X = self._sigma()
        dx, self.P, nu, Pzz = unscented_update(self.P, d, self._images(h, d, X, G), self.Wm, self.Wc, z, R, ang,
                                               t, name, innovation=True)
        self.innovation = (nu, Pzz)
        self.x = boxplus(self.x, dx[None, :])
        if len(self.aug):
            self.aug.x = self.aug.x + dx[N_STATES:]
        # positive definiteness is checked by the Cholesky of the next sigma-point draw, which names this update


def unscented_update(P, d, Z, Wm, Wc, z, R, angles=None, t=0.0, name="update", innovation=False):
    """The UKF measurement update on sigma-point deviations (Julier et al. 1995; Wan and van der Merwe 2000).

    Parameters
    ----------
    P : (n, n) prior covariance; d : (2n+1, n) sigma-point deviations from the prior mean;
    Z : (2n+1, m) the measurement model at the sigma points; Wm, Wc : weights;
    z : (m,) measurement; R : (m, m) its covariance;
    angles : (m,) bool, components that are angles (residuals wrapped to (-pi, pi]);
    innovation : bool, also return the innovation ``nu`` (m,) and its covariance ``Pzz`` (m, m).

    Returns
    -------
    dx : (n,) the correction to add to the prior mean; P : (n, n) the posterior covariance
    (then ``nu``, ``Pzz`` with ``innovation``).
    """
    ang = np.zeros(z.size, bool) if angles is None else np.asarray(angles, bool)
    any_ang = ang.any()
    zbar = Wm @ Z
    if any_ang:  # angles: mean of residuals about the first sigma point
        zbar[ang] = Z[0, ang] + Wm @ wrap_pi(Z[:, ang] - Z[0, ang])
    dz = Z - zbar
    if any_ang:
        dz[:, ang] = wrap_pi(dz[:, ang])
    Wc_col = Wc[:, None]
    Pzz = (dz * Wc_col).T @ dz + R
    Pxz = (d * Wc_col).T @ dz
    nu = z - zbar
    if any_ang:
        nu[ang] = wrap_pi(nu[ang])
    Lz = _chol(Pzz, t, name)
    K = _solve(Lz.T, _solve(Lz, Pxz.T)).T
    Pn = P - K @ Pzz @ K.T
    if innovation:
        return K @ nu, 0.5 * (Pn + Pn.T), nu, Pzz
    return K @ nu, 0.5 * (Pn + Pn.T)


class EKF(_Augmented):
    """15-state error-state EKF with the same measurements and mechanization (and the augmented states of
    :class:`Augmentation` as further columns of ``H`` and diagonal entries of the transition)."""

    name = "ekf"
    #: keep the transition matrix of each prediction in ``link`` (for the smoother)
    keep_link = False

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
        self.innovation = None
        self.aug = Augmentation()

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

    def predict(self, dtheta, dv, dt, pdth, pdv, t, reset=None):
        """Propagate over the increments; ``reset`` (A,) bool: the augmented states that start anew here."""
        T = dt * dtheta.shape[0]
        x = self.x
        q_start = x.q[0].copy()
        propagate_batch(x.q, x.v, x.pos, pdth[None, :].copy(), pdv[None, :].copy(), dtheta, dv, dt, x.bg, x.ba)
        # the cycle's attitude for the couplings: half-way between start and end. With the string
        # turning 10 deg/s the attitude at the start of a 1 s cycle would resolve the mean specific
        # force (and the biases) about 5 deg off, i.e. ~0.5 m/s^2 of false horizontal force
        q_end = x.q[0]
        q_mid = q_start + (q_end if q_start @ q_end >= 0 else -q_end) if self.coupling == "mid" else q_start
        C = dcm_batch((q_mid / np.linalg.norm(q_mid))[None, :])[0]
        F = self.F(C)
        F[VEL, ATT] = -_skew(C @ (dv.sum(axis=0) / T - x.ba[0]))
        Phi = np.eye(N_STATES) + F * T + 0.5 * (F @ F) * T * T
        if not len(self.aug):
            Q = self.cfg.Q(T)
        else:
            a = self.aug.factors(T, reset)
            Phi = self.aug.transition(Phi, a)
            Q = self.aug.noise(self.cfg.Q(T), a)
            self.aug.x = self.aug.x * a
        if self.keep_link:
            self.link = Phi
        self.P = Phi @ self.P @ Phi.T + Q
        self.P = 0.5 * (self.P + self.P.T)
        self.t = t

    def _linearize(self, h, ang, G):
        z0, H = measurement_jacobian(self.x, h, ang)
        if len(self.aug):
            z0 = z0 + G @ self.aug.x
            H = np.column_stack([H, G])
        return z0, H

    def prior_nis(self, ups, aug_rows=None):
        """The NIS each update of ``ups`` would have on its own, before any of them is applied
        (``aug_rows``: each update's sensitivities (rows, A) to the augmented states, when there are any)."""
        out = []
        for i, u in enumerate(ups):
            z0, H = self._linearize(u.h, u.angles, None if aug_rows is None else _aug_rows([aug_rows[i]]))
            nu = u.z - z0
            nu[u.angles] = wrap_pi(nu[u.angles])
            out.append(float(nu @ np.linalg.solve(H @ self.P @ H.T + u.R, nu)))
        return out

    def update(self, ups, t, aug_rows=None):
        """Apply the updates ``ups`` stacked (``aug_rows``: their sensitivities to the augmented states)."""
        if not ups:
            return
        z, R, h, ang, name = _stack(ups)
        z0, H = self._linearize(h, ang, None if aug_rows is None else _aug_rows(aug_rows))
        nu = z - z0
        nu[ang] = wrap_pi(nu[ang])
        S = H @ self.P @ H.T + R
        Ls = _chol(S, t, name)
        self.innovation = (nu.copy(), S)
        K = np.linalg.solve(Ls.T, np.linalg.solve(Ls, H @ self.P)).T
        dx = K @ nu
        self.x = boxplus(self.x, dx[None, :])
        if len(self.aug):
            self.aug.x = self.aug.x + dx[N_STATES:]
        I_KH = np.eye(self.P.shape[0]) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form
        self.P = 0.5 * (self.P + self.P.T)
        _chol(self.P, t, name)


#: central-difference steps of the EKF's measurement Jacobians, per state (m, m/s, rad, rad/s, m/s^2)
_JAC_STEP = np.r_[[1e-3] * 3, [1e-4] * 3, [1e-6] * 3, [1e-9] * 3, [1e-7] * 3]
_JAC_DELTAS = np.vstack([np.zeros((1, N_STATES)), np.diag(_JAC_STEP), -np.diag(_JAC_STEP)])


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def kind_nis(nu, S, sizes):
    """NIS ``nu_k^T S_kk^-1 nu_k`` of each block of a stacked innovation.

    ``nu`` (m,) and ``S`` (m, m): the stacked innovation and its covariance;
    ``sizes``: the rows of each update in stacking order. Returns a list, one
    NIS per update: each is chi-square with its rows as degrees of freedom
    when the filter is consistent.
    """
    out = []
    i = 0
    for m in sizes:
        v = nu[i:i + m]
        out.append(float(v @ _solve(S[i:i + m, i:i + m], v)))
        i += m
    return out


def run_filter(filt, imu, meas: Measurements, origin, k_start: int, progress=None, full_cov=False,
               smooth=False, inflate=None, gate=None, gate_inflate=None, max_consecutive=3) -> Estimates:
    """Run ``filt`` (UKF, EKF or :class:`mwd.reduced.ReducedUKF`) from IMU sample ``k_start`` through every epoch
    of ``meas``.

    The filter cycle is the measurement epoch: propagate over the IMU samples
    since the last epoch, then apply the updates of the epoch stacked into
    one measurement. The estimates carry the NIS of each update kind at each
    epoch (:attr:`Estimates.nis`, from the block of the stacked innovation
    that is the kind's) and, with ``full_cov``, the whole covariance after
    each epoch (:attr:`Estimates.cov`, 1.8 kB an epoch); with ``smooth`` also
    the predicted moments and the link between epochs that
    :func:`mwd.smoother.smooth` needs (:attr:`Estimates.moments`, 5.5 kB an
    epoch with the covariances). None of these changes the filter's arithmetic.

    Shock recovery (:mod:`mwd.shocks`; both None: off): ``inflate`` (n, 15)
    variances added to the covariance after the prediction of each of the
    ``n`` epochs run; ``gate`` (K,) NIS thresholds per update kind: an update
    whose NIS on its own exceeds its kind's threshold is left out of the
    epoch and marked in :attr:`Estimates.rejected`; ``gate_inflate`` (15,)
    variances are then added after the next epoch's prediction (a rejected
    update flags a shock the data did not show as saturation: the filter
    widens its covariance by what a shock can do and resumes). A kind
    rejected at ``max_consecutive`` epochs in a row passes the gate at the
    next.
    """
    full_cov = full_cov or smooth
    _aug_setup(filt, meas)
    if isinstance(filt, EKF) and filt.compiled:
        return _run_ekf_compiled(filt, imu, meas, origin, k_start, progress, full_cov, smooth, inflate, gate,
                                 gate_inflate, max_consecutive)
    if hasattr(filt, "run_compiled"):  # a filter that runs its own compiled loop (mwd.reduced.ReducedUKF)
        if smooth or inflate is not None or gate is not None:
            raise ValueError(f"{filt.name}: the smoother and the shock recovery run with the ukf and ekf "
                             "filters only")
        return filt.run_compiled(imu, meas, origin, k_start, progress, full_cov)
    epochs = np.nonzero(meas.k > k_start)[0]
    n = epochs.size
    _check_recovery(inflate, gate, n, gate_inflate)
    out_rej = np.zeros((n, len(KIND_NAMES)), bool) if gate is not None else None
    pending = False
    in_a_row = np.zeros(len(KIND_NAMES), np.int64)
    table = tabulate(meas, epochs, meas.config)
    n_aug = len(filt.aug)
    if n_aug:
        table, aug_g, aug_reset = augmented_table(filt.aug.names, table, meas, epochs, filt.cfg)
        out_aug = np.empty((n, 2 * n_aug))
    ns = filt.P.shape[0]
    out_q = np.empty((n, 4))
    out_v = np.empty((n, 3))
    out_p = np.empty((n, 3))
    out_bg = np.empty((n, 3))
    out_ba = np.empty((n, 3))
    out_s = np.empty((n, N_STATES))
    out_nis = np.full((n, len(KIND_NAMES)), np.nan)
    out_cov = np.empty((n, ns, ns)) if full_cov else None
    mom = ForwardMoments.empty(n, "cross" if isinstance(filt, UKF) else "transition", out_cov, ns) if smooth else None
    filt.keep_link = smooth
    k_prev = k_start
    counts = {}
    chain = meas.survey  # survey mode: the station coordinates from the filter's own surveys
    cuts = set() if chain is None else set(chain.cuts(epochs))
    stacked = isinstance(filt, UKF) and gate is None
    r0, Cen = origin_frame(origin) if stacked else (None, None)
    for i, j in enumerate(epochs):
        if i in cuts:
            chain.before(i, epochs, filt.x.q[0], table)
        k = meas.k[j]
        # increments k_prev .. k-1 take the state from sample k_prev to sample k
        pd = (imu.dtheta[k_prev - 1], imu.dv[k_prev - 1]) if k_prev > 0 else (np.zeros(3), np.zeros(3))
        if n_aug:
            filt.predict(imu.dtheta[k_prev:k], imu.dv[k_prev:k], imu.dt, pd[0], pd[1], meas.t[j], aug_reset[i])
        else:
            filt.predict(imu.dtheta[k_prev:k], imu.dv[k_prev:k], imu.dt, pd[0], pd[1], meas.t[j])
        if inflate is not None and inflate[i].any():
            filt.P = filt.P + np.diag(inflate[i])
        if pending:
            filt.P = filt.P + np.diag(gate_inflate)
            pending = False
        if smooth:
            x = filt.x
            mom.q_pred[i], mom.v_pred[i], mom.pos_pred[i], mom.bg_pred[i], mom.ba_pred[i] = \
                x.q[0], x.v[0], x.pos[0], x.bg[0], x.ba[0]
            mom.P_pred[i], mom.link[i] = filt.P, filt.link
            if n_aug:
                mom.aug_pred[i] = filt.aug.x
        if stacked:  # the UKF without the gate: the epoch's updates stacked straight from the table
            codes, rows, z, rd, ang = stacked_at(table, i, filt.x)
            if codes.size:
                names = [KIND_NAMES[c] for c in codes]
                G = _aug_rows([aug_g[i, c, :nr] for c, nr in zip(codes, rows)]) if n_aug else None
                filt.update_stacked(z, np.diag(rd), _images_fn(codes, rows, table.aux[i], r0, Cen, z.size), ang,
                                    "+".join(names), meas.t[j], G)
                for c, name, v in zip(codes, names, kind_nis(*filt.innovation, rows)):
                    counts[name] = counts.get(name, 0) + 1
                    out_nis[i, c] = v
            if n_aug:
                out_aug[i, :n_aug] = filt.aug.x
                out_aug[i, n_aug:] = np.sqrt(np.diag(filt.P)[N_STATES:])
            _record(filt, i, out_q, out_v, out_p, out_bg, out_ba, out_s, out_cov)
            k_prev = k
            if progress is not None:
                progress(i + 1, n)
            continue
        ups = updates_at(table, i, filt.x, origin)
        aug_rows = (lambda us: [aug_g[i, KIND_NAMES.index(u.name), :u.z.size] for u in us]) if n_aug else None
        if gate is not None and ups:
            kept = []
            for u, v in zip(ups, filt.prior_nis(ups, aug_rows(ups)) if n_aug else filt.prior_nis(ups)):
                c = KIND_NAMES.index(u.name)
                if v > gate[c] and in_a_row[c] < max_consecutive:
                    out_rej[i, c] = True
                    out_nis[i, c] = v
                    pending = gate_inflate is not None
                    in_a_row[c] += 1
                else:
                    kept.append(u)
                    in_a_row[c] = 0
            ups = kept
        for u in ups:
            counts[u.name] = counts.get(u.name, 0) + 1
        if n_aug:
            filt.update(ups, meas.t[j], aug_rows(ups))
            out_aug[i, :n_aug] = filt.aug.x
            out_aug[i, n_aug:] = np.sqrt(np.diag(filt.P)[N_STATES:])
        else:
            filt.update(ups, meas.t[j])
        if ups:
            for u, v in zip(ups, kind_nis(*filt.innovation, [u.z.size for u in ups])):
                out_nis[i, KIND_NAMES.index(u.name)] = v
        _record(filt, i, out_q, out_v, out_p, out_bg, out_ba, out_s, out_cov)
        k_prev = k
        if progress is not None:
            progress(i + 1, n)
    return Estimates(meas.t[epochs], out_q, out_v, out_p, out_bg, out_ba, out_s, [counts], out_nis, out_cov,
                     rejected=out_rej, moments=mom, **(_aug_out(filt.aug.names, out_aug) if n_aug else {}))


def _record(filt, i, out_q, out_v, out_p, out_bg, out_ba, out_s, out_cov):
    """Write the estimate and standard deviations after epoch ``i`` (and the covariance, when kept)."""
    if out_cov is not None:
        out_cov[i] = filt.P
    x = filt.x
    out_q[i], out_v[i], out_p[i], out_bg[i], out_ba[i] = x.q[0], x.v[0], x.pos[0], x.bg[0], x.ba[0]
    out_s[i] = np.sqrt(np.diag(filt.P)[:N_STATES])


def _images_fn(codes, rows, aux, r0, Cen, m):
    """The stacked model ``h(X) -> (s, m)`` of the kinds ``codes`` at one epoch (parameters ``aux`` (K, N_AUX)),
    compiled (:func:`mwd.updates.compiled_images`)."""
    return lambda X: compiled_images(codes, rows, aux, X.q, X.v, X.pos, r0, Cen, m)


def _aug_setup(filt, meas):
    """Add the augmented states ``filt``'s configuration asks for (the MD error, then the interference)."""
    cfg = filt.cfg
    md = bool(getattr(cfg, "md_error_state", False))
    axes = INTERFERENCE_AXES[getattr(cfg, "interference_state", "off")]
    hb = bool(getattr(cfg, "heading_bias_state", False))
    if not (md or axes or hb):
        return
    if not hasattr(filt, "aug"):
        key, what = ("md_error_state", "MD error state") if md else ("interference_state", "interference states") \
            if axes else ("heading_bias_state", "heading-bias state")
        raise ValueError(f"{key}: the {filt.name} filter has no {what} (ukf and ekf have)")
    if md and filt.aug.index(MD_STATE) is None:
        filt.augment_md(meas.config.md_sigma, meas.config.md_corr_time)
    names = tuple(INTERFERENCE_STATES[a] for a in axes)
    if axes and filt.aug.index(names[0]) is None:
        filt.augment(names, [cfg.interference_sigma] * len(names), [math.inf] * len(names))
    if hb and filt.aug.index(HEADING_BIAS_STATE) is None:  # in units of the aiding's heading sigma (rad)
        filt.augment((HEADING_BIAS_STATE,), [meas.config.heading_sigma], [math.inf])


def augmented_table(names, table, meas, epochs, fcfg=None):
    """The updates of ``table`` for a filter with the augmented states ``names``, and their sensitivities.

    Each state's provider: the MD error, :func:`mwd.updates.md_state_table`
    (which also takes the MD part out of the station and CUPT noise); the
    interference states, :func:`mwd.interference.interference_state_table`
    (heading rows, reset at each new bottom-hole assembly); the heading bias,
    :func:`mwd.updates.heading_bias_table` (stationary heading rows, reset at
    each stop; their noise the white part, from ``fcfg.heading_white`` of the
    filter's :class:`FilterConfig`).

    Returns
    -------
    EpochTable
        The table the filter uses.
    (n, K, MAX_ROWS, A) array
        ``G``: the derivative of each kind's model by each state.
    (n, A) bool array
        The epochs at which each state starts anew (its transition factor 0).
    """
    from .interference import interference_state_table

    n, A = len(epochs), len(names)
    G = np.zeros((n, N_KINDS, MAX_ROWS, A))
    reset = np.zeros((n, A), bool)
    if MD_STATE in names:
        table, g = md_state_table(table, meas, epochs, meas.config)
        G[..., names.index(MD_STATE)] = g
    itf = [k for k, name in enumerate(names) if name in INTERFERENCE_STATES]
    if itf:
        g, r = interference_state_table(table, meas, epochs, meas.config)
        for k in itf:
            G[..., k] = g[..., INTERFERENCE_STATES.index(names[k])]
            reset[:, k] = r
    if HEADING_BIAS_STATE in names:
        k = names.index(HEADING_BIAS_STATE)
        white = (0.0, 0.0) if fcfg is None else fcfg.heading_white
        table, G[..., k], reset[:, k] = heading_bias_table(table, meas, epochs, meas.config, white)
    unknown = [name for name in names if name not in (MD_STATE, HEADING_BIAS_STATE) and name not in INTERFERENCE_STATES]
    if unknown:
        raise ValueError(f"augmented states: no sensitivity table for {unknown[0]!r}")
    return table, G, reset


def _aug_out(names, out_aug):
    A = len(names)
    out = {"aug_names": tuple(names), "aug": out_aug[:, :A].copy(), "aug_sigma": out_aug[:, A:].copy()}
    if MD_STATE in names:
        i = names.index(MD_STATE)
        out["md"], out["md_sigma"] = out_aug[:, i].copy(), out_aug[:, A + i].copy()
    return out


def _check_recovery(inflate, gate, n, gate_inflate=None):
    if gate_inflate is not None and np.shape(gate_inflate) != (N_STATES,):
        raise ValueError(f"gate_inflate: shape {np.shape(gate_inflate)} must be ({N_STATES},)")
    if inflate is not None and np.shape(inflate) != (n, N_STATES):
        raise ValueError(f"inflate: shape {np.shape(inflate)} must be ({n}, {N_STATES}), one row per epoch run")
    if gate is not None and np.shape(gate) != (len(KIND_NAMES),):
        raise ValueError(f"gate: shape {np.shape(gate)} must be ({len(KIND_NAMES)},), one threshold per kind")


#: epochs per call of the compiled EKF loop (the progress callback runs between calls)
EKF_CHUNK = 2000


def compiled_outputs(n, ns, full_cov):
    """The arrays a compiled filter loop fills for ``n`` epochs of an ``ns``-state covariance.

    Returns ``out`` (the list ``q`` (n, 4), ``v``, ``pos``, ``bg``, ``ba`` (n, 3) and the state sigmas
    (n, 15)), the update counts per kind, the NIS per epoch and kind (NaN where none) and the covariances
    (n, ns, ns), or an empty (0, ns, ns) array without ``full_cov``."""
    out = [np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
           np.empty((n, N_STATES))]
    return (out, np.zeros(len(KIND_NAMES), np.int64), np.full((n, len(KIND_NAMES)), np.nan),
            np.empty((n if full_cov else 0, ns, ns)))


def run_in_chunks(filt, meas: Measurements, epochs, tab, k_start, chunk, run_chunk, progress, describe):
    """Drive a compiled filter loop over ``epochs`` a chunk at a time, the progress callback between chunks.

    ``run_chunk(sl, k_prev)`` runs the epochs ``epochs[sl]`` from IMU sample ``k_prev`` and returns the
    index in the chunk of the epoch whose covariance failed (-1 if none) and the loop's stage code. In
    survey mode (``meas.survey``) the chunks end at the stations, whose coordinates come from the filter's
    own surveys (:func:`mwd.survey_mode.chunk_ranges`). Sets ``filt.t`` to each chunk's last epoch.

    Raises
    ------
    FilterDivergence
        Naming the time of the failed epoch and ``describe(stage, i)`` of its index among the epochs.
    """
    n = epochs.size
    k_prev = k_start
    chain = meas.survey
    for a, b in survey_mode.chunk_ranges(n, chunk, chain, epochs):
        if chain is not None:
            chain.before(a, epochs, filt.x.q[0], tab)
        j_bad, stage = run_chunk(slice(a, b), int(k_prev))
        if j_bad >= 0:
            j = epochs[a + j_bad]
            raise FilterDivergence(f"covariance not positive definite at t = {meas.t[j]:.2f} s "
                                   f"{describe(stage, a + j_bad)}")
        k_prev = meas.k[epochs[b - 1]]
        filt.t = meas.t[epochs[b - 1]]
        if progress is not None:
            progress(b, n)


def _run_ekf_compiled(filt, imu, meas: Measurements, origin, k_start, progress, full_cov=False, smooth=False,
                      inflate=None, gate=None, gate_inflate=None, max_consecutive=3):
    fc = filt.cfg
    epochs = np.nonzero(meas.k > k_start)[0]
    n = epochs.size
    _check_recovery(inflate, gate, n, gate_inflate)
    g_infl = np.zeros(N_STATES) if gate_inflate is None else np.asarray(gate_inflate, dtype=float)
    infl = np.zeros((0, N_STATES)) if inflate is None else np.ascontiguousarray(inflate, dtype=float)
    thresholds = np.full(len(KIND_NAMES), np.inf) if gate is None else np.asarray(gate, dtype=float)
    out_rej = np.zeros((n, len(KIND_NAMES)), np.bool_)
    in_a_row = np.zeros(len(KIND_NAMES), np.int64)
    tab = tabulate(meas, epochs, meas.config)
    aug = filt.aug
    n_aug = len(aug)
    aug_g = np.zeros((0, N_KINDS, MAX_ROWS, 0))
    aug_reset = np.zeros((0, 0), np.bool_)
    if n_aug:
        tab, aug_g, aug_reset = augmented_table(aug.names, tab, meas, epochs, fc)
    aug.x = np.ascontiguousarray(aug.x, dtype=float)
    aug_start = aug.x.copy()
    out_aug = np.empty((n, 2 * n_aug))
    ns = filt.P.shape[0]
    qdiag = np.repeat([fc.q_pos, fc.q_vel, fc.q_att, fc.q_bg, fc.q_ba], 3) ** 2
    r0, Cen = origin_frame(origin)
    out, counts, out_nis, out_cov = compiled_outputs(n, ns, full_cov)
    mom = ForwardMoments.empty(n if smooth else 0, "transition", out_cov, ns)
    pred = (mom.q_pred, mom.v_pred, mom.pos_pred, mom.bg_pred, mom.ba_pred, mom.P_pred, mom.link)
    x = filt.x
    ep_k = meas.k[epochs].astype(np.int64)

    def chunk(sl, k_prev):
        return _ekf.ekf_run(
            x.q, x.v, x.pos, x.bg, x.ba, filt.P, imu.dtheta, imu.dv, float(imu.dt), k_prev, ep_k[sl],
            tab.avail[sl], tab.z[sl], tab.r[sl], tab.aux[sl], tab.rows, tab.angles, qdiag, _JAC_DELTAS, _JAC_STEP,
            r0, Cen, filt.coupling == "mid", *(o[sl] for o in out), counts, out_nis[sl],
            out_cov[sl] if full_cov else out_cov, *(o[sl] for o in pred),
            infl[sl] if inflate is not None else infl, thresholds, g_infl, int(max_consecutive), in_a_row,
            out_rej[sl], aug.x, aug_g[sl] if n_aug else aug_g, aug.tau, aug.sigma,
            aug_reset[sl] if n_aug else aug_reset, out_aug[sl])

    run_in_chunks(filt, meas, epochs, tab, k_start, EKF_CHUNK, chunk, progress,
                  lambda stage, i: f"after {tab.names(i)}")
    names = {k: int(c) for k, c in zip(KIND_NAMES, counts) if c}
    if smooth and n_aug:  # the predicted augmented states: the filtered ones of the epoch before, times the factors
        filt_aug = np.vstack([aug_start[None, :], out_aug[:-1, :n_aug]])
        fac = np.exp(-imu.dt * np.diff(np.r_[k_start, ep_k])[:, None] / aug.tau[None, :])
        mom.aug_pred[:] = np.where(aug_reset, 0.0, filt_aug * fac)
    return Estimates(meas.t[epochs], *out, [names], out_nis, out_cov if full_cov else None,
                     rejected=out_rej if gate is not None else None, moments=mom if smooth else None,
                     **(_aug_out(aug.names, out_aug) if n_aug else {}))


# --------------------------------------------------------------------------
# the pieces the filters share, and what the book shows with them
# --------------------------------------------------------------------------

def sigma_deviations(P, alpha, kappa, t=0.0, what="sigma points"):
    """Merwe's scaled sigma points about a zero mean, as :class:`UKF` draws them.

    the ``sigma_points`` of filterpy's :class:`filterpy.kalman.MerweScaledSigmaPoints`
    written out (Wan and van der Merwe 2000; van der Merwe 2004): with
    ``lambda = alpha^2 (n + kappa) - n`` and ``U`` the upper Cholesky factor of
    ``(n + lambda) P``, the rows are ``0``, ``+U_k`` (k = 1..n) and ``-U_k``.

    Parameters
    ----------
    P : (n, n) array
        Covariance (units of the state squared).
    alpha, kappa : float
        Spread and secondary scaling parameters.
    t : float
        Time (s) and ``what`` the last step, named by :class:`FilterDivergence`
        when ``(n + lambda) P`` is not positive definite.

    Returns
    -------
    (2n+1, n) array
        The deviations of the sigma points from the mean.
    """
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    U = _chol(_sigma_scale(n, alpha, kappa) * P, t, what).T
    d = np.empty((2 * n + 1, n))
    d[0] = 0.0
    d[1:n + 1] = U
    d[n + 1:] = -U
    return d


def measurement_jacobian(x: NavStates, h, angles):
    """The EKF's measurement matrix: central differences of a measurement model at the estimate.

    The model ``h`` is evaluated at ``x [+] (+-eps_k e_k)`` for each of the 15
    error states, with the steps ``_JAC_STEP`` (1 mm, 0.1 mm/s, 1 microrad,
    1e-9 rad/s, 1e-7 m/s^2); differences of angle rows are wrapped.

    Parameters
    ----------
    x : NavStates
        The estimate (a batch of 1).
    h : callable
        ``h(X) -> (m, nz)`` on a batch of states, e.g. the ``h`` of an :class:`mwd.updates.Update`.
    angles : (nz,) bool array
        The rows that are angles.

    Returns
    -------
    z0 : (nz,) array
        ``h(x)``.
    H : (nz, 15) array
        ``dh / d(delta x)``, per unit of the error states (m, m/s, rad, rad/s, m/s^2).
    """
    ang = np.asarray(angles, bool)
    Z = h(boxplus(x, _JAC_DELTAS))
    dZ = Z[1:1 + N_STATES] - Z[1 + N_STATES:]
    dZ[:, ang] = wrap_pi(dZ[:, ang])
    return Z[0], (dZ / (2 * _JAC_STEP[:, None])).T


@dataclass
class UnscentedTransform:
    """The pieces of one unscented transform: sigma points ``X`` (2n+1, n), their images
    ``Y`` (2n+1, m), the weights ``Wm``, ``Wc`` (2n+1,) and the transformed ``mean`` (m,) and
    ``cov`` (m, m)."""

    X: np.ndarray
    Y: np.ndarray
    Wm: np.ndarray
    Wc: np.ndarray
    mean: np.ndarray
    cov: np.ndarray


def unscented_transform(f, mean, P, alpha=0.5, beta=2.0, kappa=0.0) -> UnscentedTransform:
    """The unscented transform of ``N(mean, P)`` through ``f`` (Julier and Uhlmann 2004).

    The sigma points and weights are those of :class:`UKF` (:func:`sigma_deviations`,
    :func:`merwe_weights`); the mean and covariance of the images are the plain
    weighted sums, for an ``f`` whose output is a vector (the UKF itself averages
    attitudes through ``[+]`` and ``[-]``).

    Parameters
    ----------
    f : callable
        ``f(X) -> (k, m)`` for points ``X`` (k, n).
    mean : (n,) array; P : (n, n) array
        The Gaussian to transform.
    alpha, beta, kappa : float
        Merwe's scaled sigma points (the :class:`FilterConfig` defaults).
    """
    mean = np.asarray(mean, dtype=float)
    d = sigma_deviations(P, alpha, kappa)
    X = mean + d
    Y = np.asarray(f(X), dtype=float)
    Wm, Wc = merwe_weights(mean.size, alpha, beta, kappa)
    ybar = Wm @ Y
    r = Y - ybar
    return UnscentedTransform(X, Y, Wm, Wc, ybar, (r * Wc[:, None]).T @ r)


def linearized_transform(f, mean, P, step=1e-6):
    """``f(mean)`` and ``J P J^T`` with ``J`` the central-difference Jacobian of ``f`` at ``mean``:
    the EKF's propagation of a Gaussian. ``f`` as in :func:`unscented_transform`; ``step`` in the
    units of the input. Returns the mean (m,) and covariance (m, m)."""
    mean = np.asarray(mean, dtype=float)
    n = mean.size
    E = step * np.eye(n)
    Y = np.asarray(f(np.vstack([mean, mean + E, mean - E])), dtype=float)
    J = ((Y[1:n + 1] - Y[n + 1:]) / (2 * step)).T
    return Y[0], J @ np.asarray(P, float) @ J.T


def tool_axis_angles(phi, inc0, azi0):
    """Inclination and azimuth (rad) of the tool axis after attitude errors ``phi``.

    The tool at inclination ``inc0`` and azimuth ``azi0`` (rad, gravity toolface 0)
    is turned by the navigation-frame rotation vectors ``phi`` (k, 2) or (k, 3)
    (East, North[, Up], rad) with the filters' ``[+]``; its angles come from the
    measurement models' own rules (:mod:`mwd.attitude`). The azimuth is returned
    within pi of ``azi0`` (no wrap at 0/2 pi), so that means of azimuths are plain
    averages. Returns (k, 2): inclination, azimuth.
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    x = NavStates(attitude.quat_from_inc_azi_tf(inc0, azi0, 0.0)[None, :], np.zeros((1, 3)),
                  np.array([[0.9, -2.0, 0.0]]), np.zeros((1, 3)), np.zeros((1, 3)))
    d = np.zeros((phi.shape[0], N_STATES))
    d[:, ATT.start:ATT.start + phi.shape[1]] = phi
    inc, azi, _ = tool_angles_batch(boxplus(x, d).q)
    return np.column_stack([inc, azi0 + wrap_pi(azi - azi0)])


def heading_jacobian(x: NavStates):
    """The heading (azimuth) row of ``H`` (15,) derived by hand, eq. 5.9 away from vertical.

    With the tool axis ``t`` (ENU) turned by ``phi`` to ``t + phi x t`` and
    ``A = atan2(t_E, t_N)``: ``dA/dphi = (t_E t_U, t_N t_U, -(t_E^2 + t_N^2)) / (t_E^2 + t_N^2)``,
    i.e. ``(-sin A cot I, -cos A cot I, -1)``; nothing else enters (rad per rad).
    """
    t = attitude.C_from_quat(x.q[0])[:, 1]
    s2 = t[0]**2 + t[1]**2
    row = np.zeros(N_STATES)
    row[ATT] = np.array([t[0] * t[2], t[1] * t[2], -s2]) / s2
    return row


def velocity_jacobian(x: NavStates):
    """The body-velocity rows of ``H`` (3, 15) derived by hand, eqs. 5.7-5.8.

    ``h = C_nb v_n``; with ``C_bn`` turned to ``(I + [phi x]) C_bn`` and ``v_n`` to ``v_n + dv``:
    ``dh = C_nb dv + C_nb [v_n x] phi`` (unitless for the velocity, m/s per rad for the attitude).
    """
    C_nb = attitude.C_from_quat(x.q[0]).T
    v = x.v[0]
    H = np.zeros((3, N_STATES))
    H[:, VEL] = C_nb
    H[:, ATT] = C_nb @ _skew(v)
    return H


def config_from_sensors(model, environment=None, base=None) -> FilterConfig:
    """A :class:`FilterConfig` whose noise densities and initial bias sigmas come from a sensor model.

    Parameters
    ----------
    model : mwd.sensors.SensorModel
        The unit's error model (SI units, :class:`mwd.sensors.TriadErrors`).
    environment : mwd.sensors.Environment, optional
        With it, the gyros' angle random walk is that of the drilling
        vibration level, ``white_noise * (1 + n_V V)`` (eq. 4.10); without,
        the quiet ``white_noise``.
    base : FilterConfig, optional
        The values the model does not give (position and velocity noise,
        the initial position, velocity and attitude sigmas, the sigma-point
        scheme, and any term the model leaves at zero); Table 5-1's filter
        (``FilterConfig()``) by default.

    Returns
    -------
    FilterConfig
        ``q_att``: the gyro angle random walk (rad/sqrt(s)); ``q_vel``: the
        accelerometer velocity random walk (m/s/sqrt(s)); ``q_bg`` and
        ``q_ba``: the bias random walk and the bias instability's
        Gauss-Markov process as a driving noise, ``sqrt(random_walk^2 + 2
        sigma^2 / tau)`` with ``sigma = bias_instability / GM_ADEV_PEAK``
        and ``tau`` its correlation time (rad/s/sqrt(s), m/s^2/sqrt(s));
        initial bias sigmas ``sqrt(bias^2 + sigma^2)`` (rad/s, m/s^2) - the
        run-to-run bias and the in-run one's steady state. A term the model
        sets to zero keeps ``base``'s value.
    """
    from dataclasses import replace

    from .allan import GM_ADEV_PEAK

    base = FilterConfig() if base is None else base

    def bias_terms(p):
        gm = p.bias_instability / GM_ADEV_PEAK
        q = math.sqrt(p.random_walk ** 2 + 2.0 * gm ** 2 / p.bias_correlation_time)
        return q, math.hypot(p.bias, gm)

    g, a = model.gyro, model.accel
    arw = g.white_noise
    if environment is not None:
        arw *= 1.0 + g.vibration_noise * environment.vibration_drilling
    q_bg, p_bg = bias_terms(g)
    q_ba, p_ba = bias_terms(a)
    p0 = list(base.p0)
    if p_bg > 0:
        p0[BG] = [p_bg] * 3
    if p_ba > 0:
        p0[BA] = [p_ba] * 3
    pick = lambda v, old: float(v) if v > 0 else old  # noqa: E731
    return replace(base, q_att=pick(arw, base.q_att), q_vel=pick(a.white_noise, base.q_vel),
                   q_bg=pick(q_bg, base.q_bg), q_ba=pick(q_ba, base.q_ba), p0=tuple(float(v) for v in p0))


def consider_md_error(est: Estimates, md_sigma: float, floor: bool = False) -> Estimates:
    """The estimates with the MD error "considered" in the position covariance they report.

    Every position the filter is given (the station coordinates and the
    continuous CUPT) is computed from the measured depth, whose error is
    nearly the same for an hour (``md_corr_time`` of :class:`mwd.aiding.AidingConfig`)
    but enters each update as independent noise: the filter's position
    covariance shrinks with the count of updates, the error does not. A
    Schmidt consider treatment (Schmidt 1966; Brown and Hwang 2012, §7.6)
    keeps that error out of the state and adds its contribution to the
    covariance, ``P_pos + S sigma_MD^2 S^T``. With the position held to the
    MD-based positions at every epoch the sensitivity ``S`` is the unit tool
    axis ``t`` (ENU, from the estimated attitude):

    * ``floor=False``: ``P_pos + sigma_MD^2 t t^T``;
    * ``floor=True``: the along-hole variance ``t^T P_pos t`` raised to
      ``sigma_MD^2`` where it is smaller (``P_pos + max(0, sigma_MD^2 - t^T
      P_pos t) t t^T``): the position along the hole is known no better than
      the depth it comes from, and no worse than the filter already says
      (needs ``est.cov``).

    The estimate, the gain and therefore every error and RMS are unchanged.

    Parameters
    ----------
    est : Estimates
        A filter's output (``cov`` (n, 15, 15) needed with ``floor``).
    md_sigma : float
        Standard deviation of the MD error (m).
    floor : bool
        Raise the along-hole variance to the MD error's instead of adding it.

    Returns
    -------
    Estimates
        A copy with ``sigma`` (and ``cov``, when kept) of the position states changed.
    """
    from dataclasses import replace

    t = attitude.C_from_quat(est.q)[:, :, 1]
    add = md_sigma ** 2 * t[:, :, None] * t[:, None, :]
    if floor:
        if est.cov is None:
            raise ValueError("consider_md_error: floor needs the full covariance (run_filter(full_cov=True))")
        along = np.einsum("ni,nij,nj->n", t, est.cov[:, POS, POS], t)
        add *= (np.maximum(md_sigma ** 2 - along, 0.0) / md_sigma ** 2)[:, None, None]
    sigma = est.sigma.copy()
    sigma[:, POS] = np.sqrt(sigma[:, POS] ** 2 + np.einsum("nii->ni", add))
    cov = None
    if est.cov is not None:
        cov = est.cov.copy()
        cov[:, POS, POS] += add
    return replace(est, sigma=sigma, cov=cov)
