"""Measurement models: the one registry of update kinds (thesis §5.2.5).

Every external measurement the filters use is an *update kind* in
:data:`KINDS`, in the order the filters stack them at an epoch:

=========  ====  =====================================================  ==============
kind       rows  measurement model                                      when
=========  ====  =====================================================  ==============
velocity   3, 1  body-frame velocity ``C_nb v_n`` (eqs. 5.7-5.8) or     drilling, MD
                 speed ``|v_n|`` (eqs. 5.5-5.6), from the MD rate
cupt       3     position minus the MCM position from the last station  drilling, MD,
                 with the state's own inclination and azimuth           ``cupt_while_
                 (§5.2.5, method 2)                                     drilling``
zupt       3     ENU velocity, zero (eq. 5.10)                          stationary
station    3     North, East, TVD of the station (MCM, method 1)        stationary, MD
heading    1     azimuth of the tool axis, or the bearing of body z     stationary,
                 near vertical (eq. 5.9); an angle; while drilling      a heading;
                 the turn-averaged azimuth (:mod:`mwd.heading`)         drilling, a
                                                                        turn's heading
=========  ====  =====================================================  ==============

("MD": no communication outage.) Each :class:`UpdateKind` holds, in one
place, everything the three filter paths need:

* ``tabulate(meas, epochs, cfg)`` - which of the epochs have the update,
  its measurement ``z``, the tabulated part of its noise variances and the
  parameters ``aux`` of its model (named by ``params``), as arrays;
* ``model(X, aux, origin, rows)`` - the NumPy model on a batch of states
  (sigma points of :class:`mwd.filters.UKF`, the central differences of
  :class:`mwd.filters.EKF`), ``(m, rows)``;
* ``noise(x, r, aux)`` - the noise variances ``(rows,)`` at the current
  estimate ``x`` (most kinds return the tabulated ``r``; the CUPT's depends
  on the state's attitude);
* ``angles`` - which rows are angles (residuals wrapped to (-pi, pi]);
* ``compiled`` and ``compiled_noise`` - the same model and noise for one
  state, compiled (numba), which :func:`mwd._ekf.ekf_run` calls through
  :func:`compiled_model` and :func:`compiled_noise`.

:func:`tabulate` stacks the kinds' tables into an :class:`EpochTable`, which
the Python filter loops (:func:`updates_at`, building :class:`Update`
objects; the UKF's :func:`stacked_at` and :func:`compiled_images`, the same
numbers without them) and the compiled EKF loop read; :mod:`mwd._ekf` knows
no kind by name.

Adding a kind
-------------
In this module only: give it the next kind code (the constants ``VELOCITY``
... ``HEADING`` below); write its ``tabulate`` and NumPy ``model`` (and
``noise``, if its noise is not the tabulated one) and their compiled
one-state counterparts with the signatures of the existing kinds; add a
branch for its code to :func:`compiled_model` (and to :func:`compiled_noise`
if its noise is not the tabulated one); append its :class:`UpdateKind` to
:data:`KINDS`, whose order is the stacking order. Raise :data:`MAX_ROWS` or
:data:`N_AUX` if it needs more. ``tests/test_updates.py`` then checks its
compiled model and noise against the NumPy ones, and
``tests/test_filters.py`` the compiled EKF against the Python one with it
among the updates. numba caches a function by its own file, so
:mod:`mwd._ekf` builds its loop with a stamp of this file's source: the loop
is recompiled (about a minute) when this file changes.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from . import earth
from ._kernels.attitude import dcm
from ._kernels.earth import local_nev
from ._kernels.filters import dcm_batch, local_nev_batch, tool_angles_batch
from ._kernels.filters import tool_angles as _inc_azi_tf
from ._kernels.survey import dogleg as _dogleg
from ._kernels.survey import ratio_factor as _ratio_factor
from ._kernels.units import wrap_2pi as _wrap_2pi
from .aiding import Measurements
from .kinematics import DRILLING
from .survey import direction_nev, dogleg, ratio_factor
from .units import wrap_2pi, wrap_pi

#: most rows of one update kind
MAX_ROWS = 3
#: most model parameters of one update kind
N_AUX = 8

#: kind codes: index in :data:`KINDS`, the stacking order
VELOCITY, CUPT, ZUPT, STATION, HEADING = 0, 1, 2, 3, 4



# --------------------------------------------------------------------------
# shared pieces
# --------------------------------------------------------------------------

@dataclass
class Update:
    """One measurement: ``z`` (nz,), ``R`` (nz, nz), the model ``h(X) -> (m, nz)``, angle mask (nz,)."""

    name: str
    z: np.ndarray
    R: np.ndarray
    h: object
    angles: np.ndarray


@functools.lru_cache(maxsize=8)
def origin_frame(origin):
    """ECEF position (m, (3,)) and ECEF-to-ENU rotation ((3, 3)) of a surface location."""
    return earth.ecef_from_geodetic(origin.lat, origin.lon, origin.h), earth.C_en(origin.lat, origin.lon)


def h_velocity_body(X):
    """Body-frame velocity ``C_nb v_n`` (m, 3), eqs. 5.7-5.8."""
    return np.einsum("nji,nj->ni", dcm_batch(X.q), X.v)


def h_speed(X):
    """Speed ``|v_n|`` (m, 1), eq. 5.5."""
    return np.linalg.norm(X.v, axis=1, keepdims=True)


def h_velocity_nav(X):
    """ENU velocity (m, 3), for the ZUPT (eq. 5.10)."""
    return X.v.copy()


def h_position(X, origin):
    """North, East, TVD about the surface location (m, 3): :func:`mwd.earth.local_from_geodetic`, compiled."""
    r0, Cen = origin_frame(origin)
    return local_nev_batch(np.ascontiguousarray(X.pos), r0, Cen)


def h_heading(X, bearing):
    """Azimuth of the tool axis, or (``bearing``) the bearing of body z from true north (m, 1), eq. 5.9."""
    inc, azi, tf = tool_angles_batch(X.q)
    return (wrap_2pi(azi + tf) if bearing else azi)[:, None]


def h_cupt(X, inc1, azi1, d_md, p_s, origin):
    """Position minus the MCM position (m, 3) from a station ``p_s`` (N, E, TVD, m) at inclination
    ``inc1`` and azimuth ``azi1`` (rad), ``d_md`` (m) behind, with each state's own inclination and
    azimuth (§5.2.5, method 2): the constraint ``pos(x) - MCM(x) = 0``."""
    t1 = direction_nev(inc1, azi1)
    inc, azi, _ = tool_angles_batch(X.q)
    b = dogleg(inc1, azi1, inc, azi)
    mcm = p_s + 0.5 * d_md * ratio_factor(b)[:, None] * (t1 + direction_nev(inc, azi))
    return h_position(X, origin) - mcm


def velocity_sigmas(cfg):
    """Standard deviations (m/s) of the MD-based velocity update along and across the tool axis.

    Along: the MD reading noise differenced over one epoch (at least 2 mm/s); across: the
    lateral-velocity sigma; both with the drilling vibration's velocity added.
    """
    vib2 = cfg.vibration_velocity**2
    sig_long = math.sqrt(max(math.sqrt(2) * cfg.md_white * cfg.update_rate, 2e-3) ** 2 + vib2)
    sig_lat = math.sqrt(cfg.lateral_velocity_sigma**2 + vib2)
    return sig_long, sig_lat


def _modes(meas, epochs):
    return (meas.mode == DRILLING)[epochs], ~meas.outage[epochs]


def _blank(n, rows, naux=0):
    return np.full((n, rows), np.nan), np.full((n, rows), np.nan), np.full((n, naux), np.nan)


def tabulated_noise(x, r, aux):
    """The tabulated noise variances ``r`` (rows,), whatever the state."""
    return r


@njit(cache=True, inline="always")
def _tabulated_noise_c(q, r_tab, aux, nr, Rd, m, C):
    for a in range(nr):
        Rd[m + a] = r_tab[a]


# --------------------------------------------------------------------------
# velocity from the MD rate (drilling)
# --------------------------------------------------------------------------

def _velocity_rows(cfg):
    return 3 if cfg.velocity_form == "vector" else 1


def _velocity_table(meas, epochs, cfg):
    drilling, md_ok = _modes(meas, epochs)
    n = epochs.size
    sig_long, sig_lat = velocity_sigmas(cfg)
    speed = meas.speed[epochs]
    if cfg.velocity_form == "vector":
        z = np.column_stack([np.zeros(n), speed, np.zeros(n)])
        r = np.tile([sig_lat**2, sig_long**2, sig_lat**2], (n, 1))
    else:
        z = speed[:, None].astype(float)
        r = np.full((n, 1), sig_long**2)
    return drilling & md_ok, z, r, np.empty((n, 0))


def _velocity_model(X, aux, origin, rows):
    return h_velocity_body(X) if rows == 3 else h_speed(X)


@njit(cache=True, inline="always")
def _velocity_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    dcm(q, C)
    if nr == 3:  # body-frame velocity C_nb v_n
        for a in range(3):
            Zi[r + a] = C[0, a] * v[0] + C[1, a] * v[1] + C[2, a] * v[2]
    else:
        Zi[r] = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)


# --------------------------------------------------------------------------
# CUPT while drilling: MCM from the last station
# --------------------------------------------------------------------------

def _cupt_table(meas, epochs, cfg):
    drilling, md_ok = _modes(meas, epochs)
    n = epochs.size
    avail = drilling & md_ok & bool(cfg.cupt_while_drilling)
    z, r, aux = _blank(n, 3, 8)
    if avail.any():
        j = epochs[avail]
        s = meas.station_id[j]
        z[avail] = 0.0
        r[avail] = meas.station_sigma[s] ** 2
        aux[avail, 0] = meas.station_inc[s]
        aux[avail, 1] = meas.station_azi[s]
        aux[avail, 2] = meas.md[j] - meas.station_md[s]
        aux[avail, 3:6] = meas.station_pos[s]
        aux[avail, 6] = cfg.md_sigma
        aux[avail, 7] = cfg.position_floor
    return avail, z, r, aux


def _cupt_model(X, aux, origin, rows):
    return h_cupt(X, aux[0], aux[1], aux[2], aux[3:6], origin)


def _cupt_noise(x, r, aux):
    # the MCM's standard deviation (§5.2.5) at the estimate's own inclination and azimuth:
    # mcm_position_sigma at (aux[0], aux[1]) and the estimate's angles, then sqrt(sig^2 + r)^2, compiled
    return _cupt_noise_one(x.q[0], r, aux, aux[7] ** 2)


@njit(cache=True)
def _cupt_noise_one(q, r, aux, floor2):
    """:func:`_cupt_noise` at one attitude ``q`` (4,), operation for operation as NumPy computes
    :func:`mwd.aiding.mcm_position_sigma` and ``sqrt(sig^2 + r)^2`` (``floor2``: the floor squared)."""
    C = np.empty((3, 3))
    inc1, azi1, md_sigma = aux[0], aux[1], aux[6]
    inc2, azi2, _ = _inc_azi_tf(q, C)
    rf = 0.5 * _ratio_factor(_dogleg(inc1, azi1, inc2, azi2))
    t1 = (math.sin(inc1) * math.cos(azi1), math.sin(inc1) * math.sin(azi1), math.cos(inc1))
    t2 = (math.sin(inc2) * math.cos(azi2), math.sin(inc2) * math.sin(azi2), math.cos(inc2))
    out = np.empty(r.shape[0])
    for a in range(r.shape[0]):
        sig = math.sqrt((rf * (t1[a] + t2[a]) * md_sigma) ** 2 + floor2)
        out[a] = math.sqrt(sig ** 2 + r[a]) ** 2
    return out


@njit(cache=True, inline="always")
def _cupt_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    inc1, azi1, d_md = aux[0], aux[1], aux[2]
    t1 = (math.sin(inc1) * math.cos(azi1), math.sin(inc1) * math.sin(azi1), math.cos(inc1))
    inc, azi, tf = _inc_azi_tf(q, C)
    b = _dogleg(inc1, azi1, inc, azi)
    f = 0.5 * d_md * _ratio_factor(b)
    local_nev(pos[0], pos[1], pos[2], r0, Cen, tmp)
    t2 = (math.sin(inc) * math.cos(azi), math.sin(inc) * math.sin(azi), math.cos(inc))
    for a in range(3):
        Zi[r + a] = tmp[a] - (aux[3 + a] + f * (t1[a] + t2[a]))


@njit(cache=True, inline="always")
def _cupt_noise_c(q, r_tab, aux, nr, Rd, m, C):
    inc1, azi1, md_sigma, pos_floor = aux[0], aux[1], aux[6], aux[7]
    inc2, azi2, _ = _inc_azi_tf(q, C)
    rf = 0.5 * _ratio_factor(_dogleg(inc1, azi1, inc2, azi2))
    t1 = (math.sin(inc1) * math.cos(azi1), math.sin(inc1) * math.sin(azi1), math.cos(inc1))
    t2 = (math.sin(inc2) * math.cos(azi2), math.sin(inc2) * math.sin(azi2), math.cos(inc2))
    for a in range(3):
        sig2 = (rf * (t1[a] + t2[a]) * md_sigma) ** 2 + pos_floor ** 2
        Rd[m + a] = sig2 + r_tab[a]


# --------------------------------------------------------------------------
# ZUPT (stationary)
# --------------------------------------------------------------------------

def _zupt_table(meas, epochs, cfg):
    drilling, _ = _modes(meas, epochs)
    n = epochs.size
    return ~drilling, np.zeros((n, 3)), np.full((n, 3), cfg.zupt_sigma**2), np.empty((n, 0))


def _zupt_model(X, aux, origin, rows):
    return h_velocity_nav(X)


@njit(cache=True, inline="always")
def _zupt_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    for a in range(3):
        Zi[r + a] = v[a]


# --------------------------------------------------------------------------
# station coordinates (stationary)
# --------------------------------------------------------------------------

def _first_per_epoch(epoch_of, n):
    """Index of the first item at each of ``n`` epochs (-1 where none), from ``epoch_of`` (s,), -1 = none."""
    first = np.full(n, -1, np.int64)
    for s in range(epoch_of.size - 1, -1, -1):
        if epoch_of[s] >= 0:
            first[epoch_of[s]] = s
    return first


def _station_table(meas, epochs, cfg):
    drilling, md_ok = _modes(meas, epochs)
    n = epochs.size
    fix = _first_per_epoch(meas.station_epoch, meas.t.size)[epochs]
    avail = ~drilling & md_ok & (fix >= 0)
    z, r, aux = _blank(n, 3)
    z[avail] = meas.station_pos[fix[avail]]
    r[avail] = meas.station_sigma[fix[avail]] ** 2
    return avail, z, r, aux


def _station_model(X, aux, origin, rows):
    return h_position(X, origin)


@njit(cache=True, inline="always")
def _station_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    local_nev(pos[0], pos[1], pos[2], r0, Cen, tmp)
    for a in range(3):
        Zi[r + a] = tmp[a]


# --------------------------------------------------------------------------
# magnetometer heading (stationary)
# --------------------------------------------------------------------------

def _heading_table(meas, epochs, cfg):
    drilling, _ = _modes(meas, epochs)
    n = epochs.size
    if cfg.heading_mode == "epoch":
        head = np.asarray(meas.epoch_heading, float)[epochs]
        bear = np.asarray(meas.epoch_heading_is_bearing, bool)[epochs]
    else:
        s = _first_per_epoch(meas.heading_epoch, meas.t.size)[epochs]
        ok = s >= 0
        head = np.full(n, np.nan)
        bear = np.zeros(n, bool)
        head[ok] = np.asarray(meas.heading, float)[s[ok]]
        bear[ok] = np.asarray(meas.heading_is_bearing, bool)[s[ok]]
    avail = ~drilling & np.isfinite(head)
    z, r, aux = _blank(n, 1, 1)
    z[avail, 0] = head[avail]
    sigma = meas.heading_sigma
    if sigma is None:
        r[avail, 0] = cfg.heading_sigma**2
    else:  # the station's own (the stop's heading error is the station's)
        r[avail, 0] = sigma[np.asarray(meas.station_id)[epochs][avail]] ** 2
    if cfg.heading_mode == "epoch" and cfg.heading_per_stop:
        # one error per stop: n headings of n sigma^2 each carry the information of one of sigma^2
        # (n counted over all epochs of the stop, whichever epochs are tabulated here)
        every = (np.asarray(meas.mode) != DRILLING) & np.isfinite(np.asarray(meas.epoch_heading, float))
        stop_all = np.asarray(meas.station_id)
        per_stop = np.bincount(stop_all[every], minlength=int(stop_all.max(initial=0)) + 1)
        r[avail, 0] *= per_stop[stop_all[epochs][avail]]
    aux[avail, 0] = bear[avail]
    if cfg.heading_while_drilling and meas.hwd_heading is not None:
        # while drilling: the turn-averaged azimuth (mwd.heading), its variance with the stand's shared error
        hw = np.asarray(meas.hwd_heading, float)[epochs]
        more = drilling & np.isfinite(hw)
        z[more, 0] = hw[more]
        r[more, 0] = np.asarray(meas.hwd_sigma, float)[epochs][more] ** 2
        aux[more, 0] = 0.0
        avail = avail | more
    return avail, z, r, aux


def _heading_model(X, aux, origin, rows):
    return h_heading(X, bool(aux[0]))


@njit(cache=True, inline="always")
def _heading_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    inc, azi, tf = _inc_azi_tf(q, C)
    Zi[r] = _wrap_2pi(azi + tf) if aux[0] != 0.0 else azi


# --------------------------------------------------------------------------
# the registry
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class UpdateKind:
    """One kind of update: its name, code, rows, angle rows, model parameters, tables, models and noise.

    Attributes
    ----------
    name : str
        The name in the filters' update counts and divergence messages.
    code : int
        Index in :data:`KINDS` (the stacking order) and in the compiled dispatch.
    sizes : tuple of int
        The numbers of measured components the model can have (at most :data:`MAX_ROWS`).
    rows : callable
        ``rows(cfg) -> int``: the one of ``sizes`` for an :class:`mwd.aiding.AidingConfig`.
    angles : tuple of bool
        Per row (the first ``rows`` apply): the component is an angle (rad).
    params : tuple of str
        Names of the model parameters ``aux`` (at most :data:`N_AUX`).
    tabulate : callable
        ``tabulate(meas, epochs, cfg) -> (avail (n,), z (n, rows), r (n, rows), aux (n, len(params)))``.
    model : callable
        ``model(X, aux, origin, rows) -> (m, rows)`` on a batch of ``m`` states.
    noise : callable
        ``noise(x, r, aux) -> (rows,)`` variances at the estimate ``x`` (a batch of 1).
    compiled, compiled_noise : numba functions
        One state: ``compiled(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)`` writes the
        model into ``Zi[r:r + nr]``; ``compiled_noise(q, r_tab, aux, nr, Rd, m, C)`` the
        variances into ``Rd[m:m + nr]`` (``C`` (3, 3), ``tmp`` (3,) scratch).
    """

    name: str
    code: int
    sizes: tuple
    rows: Callable
    angles: tuple
    params: tuple
    tabulate: Callable
    model: Callable
    compiled: object
    noise: Callable = tabulated_noise
    compiled_noise: object = _tabulated_noise_c


#: the update kinds, in the order the filters stack them at an epoch
KINDS = (
    UpdateKind("velocity", VELOCITY, sizes=(3, 1), rows=_velocity_rows, angles=(False,) * 3, params=(),
               tabulate=_velocity_table, model=_velocity_model, compiled=_velocity_c),
    UpdateKind("cupt", CUPT, sizes=(3,), rows=lambda cfg: 3, angles=(False,) * 3,
               params=("inc1", "azi1", "d_md", "north_s", "east_s", "tvd_s", "md_sigma", "position_floor"),
               tabulate=_cupt_table, model=_cupt_model, compiled=_cupt_c,
               noise=_cupt_noise, compiled_noise=_cupt_noise_c),
    UpdateKind("zupt", ZUPT, sizes=(3,), rows=lambda cfg: 3, angles=(False,) * 3, params=(),
               tabulate=_zupt_table, model=_zupt_model, compiled=_zupt_c),
    UpdateKind("station", STATION, sizes=(3,), rows=lambda cfg: 3, angles=(False,) * 3, params=(),
               tabulate=_station_table, model=_station_model, compiled=_station_c),
    UpdateKind("heading", HEADING, sizes=(1,), rows=lambda cfg: 1, angles=(True,), params=("bearing",),
               tabulate=_heading_table, model=_heading_model, compiled=_heading_c),
)
#: names of :data:`KINDS`, in order
KIND_NAMES = tuple(k.name for k in KINDS)
N_KINDS = len(KINDS)

for _i, _k in enumerate(KINDS):
    if _k.code != _i:
        raise RuntimeError(f"mwd.updates: kind {_k.name!r} has code {_k.code} at index {_i} of KINDS")
    if len(_k.params) > N_AUX or max(_k.sizes) > MAX_ROWS or len(_k.angles) < max(_k.sizes):
        raise RuntimeError(f"mwd.updates: kind {_k.name!r}: more parameters than N_AUX, more rows than "
                           "MAX_ROWS, or fewer angle flags than rows")


def kind(name) -> UpdateKind:
    """The registered :class:`UpdateKind` called ``name``; ValueError for a name not in :data:`KINDS`."""
    for k in KINDS:
        if k.name == name:
            return k
    raise ValueError(f"update kind: {name!r} is not registered in mwd.updates (known: {', '.join(KIND_NAMES)})")


@njit(cache=True)
def compiled_model(code, q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp):
    """The compiled model of kind ``code`` at one state, into ``Zi[r:r + nr]`` (one branch per kind)."""
    if code == VELOCITY:
        _velocity_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)
    elif code == CUPT:
        _cupt_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)
    elif code == ZUPT:
        _zupt_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)
    elif code == STATION:
        _station_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)
    elif code == HEADING:
        _heading_c(q, v, pos, aux, r0, Cen, Zi, r, nr, C, tmp)
    else:
        raise ValueError("update kind: no compiled model for this code in mwd.updates.compiled_model")


@njit(cache=True)
def compiled_noise(code, q, r_tab, aux, nr, Rd, m, C):
    """The compiled noise variances of kind ``code`` at one state, into ``Rd[m:m + nr]``."""
    if code == CUPT:
        _cupt_noise_c(q, r_tab, aux, nr, Rd, m, C)
    elif 0 <= code < N_KINDS:
        _tabulated_noise_c(q, r_tab, aux, nr, Rd, m, C)
    else:
        raise ValueError("update kind: no compiled noise for this code in mwd.updates.compiled_noise")


@njit(cache=True)
def stack_epoch(j, q, avail, rows, tab_z, tab_r, tab_aux, angles, z, Rd, ang, kinds, nrow, counts, C):
    """Stack the updates available at epoch ``j`` of an :class:`EpochTable`, in the order of the kinds, for the
    compiled filter loops: their measurements into ``z``, noise variances (at attitude ``q``) into ``Rd`` and
    angle flags into ``ang``; the kind codes and rows of each into ``kinds`` and ``nrow``; ``counts`` (K,)
    counts them. Returns ``(updates, rows)`` stacked."""
    nu_ = 0
    m = np.int64(0)  # not the literal 0, for which numba would compile compiled_noise once more
    for u in range(rows.shape[0]):
        if avail[j, u]:
            nr = rows[u]
            compiled_noise(u, q, tab_r[j, u], tab_aux[j, u], nr, Rd, m, C)
            for a in range(nr):
                z[m + a] = tab_z[j, u, a]
                ang[m + a] = angles[u, a]
            kinds[nu_], nrow[nu_] = u, nr
            counts[u] += 1
            nu_ += 1
            m += nr
    return nu_, m


@njit(cache=True)
def compiled_model_batch(code, q, v, pos, aux, r0, Cen, nr):
    """:func:`compiled_model` of states ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3): (m, nr)."""
    m = q.shape[0]
    out = np.empty((m, nr))
    C = np.empty((3, 3))
    tmp = np.empty(3)
    for i in range(m):
        compiled_model(code, q[i], v[i], pos[i], aux, r0, Cen, out[i], np.int64(0), nr, C, tmp)
    return out


@njit(cache=True)
def compiled_noise_one(code, q, r_tab, aux, nr):
    """:func:`compiled_noise` at one attitude ``q`` (4,): (nr,)."""
    out = np.empty(nr)
    C = np.empty((3, 3))
    compiled_noise(code, q, r_tab, aux, nr, out, np.int64(0), C)
    return out


@njit(cache=True)
def compiled_images(codes, rows, aux, q, v, pos, r0, Cen, m):
    """The stacked models of the kinds ``codes`` (u,) with ``rows`` (u,) and parameters ``aux[code]``
    ((K, N_AUX), one epoch of an :class:`EpochTable`) at states ``q`` (s, 4), ``v``, ``pos`` (s, 3): (s, m),
    the kinds' :func:`compiled_model` side by side in the order of ``codes``."""
    s = q.shape[0]
    out = np.empty((s, m))
    C = np.empty((3, 3))
    tmp = np.empty(3)
    for i in range(s):
        r = np.int64(0)  # not the literal 0, for which numba would compile compiled_model once more
        for u in range(codes.shape[0]):
            compiled_model(codes[u], q[i], v[i], pos[i], aux[codes[u]], r0, Cen, out[i], r, rows[u], C, tmp)
            r += rows[u]
    return out


# --------------------------------------------------------------------------
# tables of the epochs
# --------------------------------------------------------------------------

@dataclass
class EpochTable:
    """The updates of ``n`` epochs, per kind of :data:`KINDS` (``K`` kinds), as the filter loops read them.

    ``avail`` (n, K) bool: the epoch has the update; ``z`` (n, K, MAX_ROWS)
    the measurements, ``r`` (n, K, MAX_ROWS) the tabulated noise variances
    and ``aux`` (n, K, N_AUX) the model parameters (NaN where unused);
    ``rows`` (K,) int64 rows per kind; ``angles`` (K, MAX_ROWS) bool.
    """

    avail: np.ndarray
    z: np.ndarray
    r: np.ndarray
    aux: np.ndarray
    rows: np.ndarray
    angles: np.ndarray

    def names(self, i):
        """The kinds available at epoch ``i`` joined by ``+``, as in divergence messages."""
        return "+".join(KIND_NAMES[c] for c in np.nonzero(self.avail[i])[0])


def tabulate(meas: Measurements, epochs, cfg) -> EpochTable:
    """Tabulate the updates of ``meas`` at epoch indices ``epochs`` for aiding configuration ``cfg``."""
    epochs = np.asarray(epochs, dtype=np.int64)
    n, K = epochs.size, len(KINDS)
    avail = np.zeros((n, K), bool)
    z = np.full((n, K, MAX_ROWS), np.nan)
    r = np.full((n, K, MAX_ROWS), np.nan)
    aux = np.full((n, K, N_AUX), np.nan)
    rows = np.zeros(K, np.int64)
    angles = np.zeros((K, MAX_ROWS), bool)
    for c, k in enumerate(KINDS):
        nr = k.rows(cfg)
        if nr not in k.sizes:
            raise ValueError(f"{k.name}: {nr} rows for this aiding configuration, not one of {k.sizes}")
        rows[c] = nr
        angles[c, :nr] = k.angles[:nr]
        a, zk, rk, xk = k.tabulate(meas, epochs, cfg)
        avail[:, c] = a
        z[:, c, :nr] = zk
        r[:, c, :nr] = rk
        aux[:, c, :xk.shape[1]] = xk
    return EpochTable(avail, z, r, aux, rows, angles)


def updates_at(table: EpochTable, i: int, x, origin) -> list:
    """The :class:`Update` list of epoch ``i`` of ``table`` for the current estimate ``x`` (a batch of 1)."""
    ups = []
    for c in np.nonzero(table.avail[i])[0]:
        k = KINDS[c]
        nr = int(table.rows[c])
        aux = table.aux[i, c]
        R = np.diag(k.noise(x, table.r[i, c, :nr], aux))
        h = functools.partial(k.model, aux=aux, origin=origin, rows=nr)
        ups.append(Update(k.name, table.z[i, c, :nr].copy(), R, h, table.angles[c, :nr].copy()))
    return ups


def stacked_at(table: EpochTable, i: int, x):
    """The updates of epoch ``i`` of ``table`` stacked in the order of the kinds, for the estimate ``x``: what
    :func:`updates_at` gives, without the :class:`Update` objects.

    Returns the kind codes (u,) int64 and their rows (u,) int64, the stacked measurement ``z`` (m,), noise
    variances (m,) (each kind's ``noise``) and angle flags (m,) bool; ``m`` 0 where the epoch has no update.
    """
    key = table.avail[i].tobytes()
    stacks = table.__dict__.setdefault("_stacks", {})  # per pattern of available kinds (a handful in a run)
    if key not in stacks:
        codes = np.flatnonzero(table.avail[i])
        rows = table.rows[codes]
        sel = np.array([c * MAX_ROWS + a for c, nr in zip(codes, rows) for a in range(nr)], np.int64)
        at = np.cumsum(np.r_[0, rows])
        own = [(int(c), at[u], at[u + 1]) for u, c in enumerate(codes) if KINDS[c].noise is not tabulated_noise]
        stacks[key] = codes, rows, sel, table.angles.reshape(-1)[sel], own
    codes, rows, sel, ang, own = stacks[key]
    z = table.z[i].reshape(-1)[sel]
    r = table.r[i].reshape(-1)[sel]
    for c, a, b in own:  # a noise that depends on the state
        r[a:b] = KINDS[c].noise(x, r[a:b], table.aux[i, c])
    return codes, rows, z, r, ang


def epoch_updates(meas: Measurements, j: int, x, origin, cfg) -> list:
    """The updates available at epoch ``j`` of ``meas`` for the current estimate ``x`` and aiding ``cfg``."""
    return updates_at(tabulate(meas, [j], cfg), 0, x, origin)


def make_update(name, z, R, origin=None, **params) -> Update:
    """An :class:`Update` of the registered kind ``name`` with measurement ``z`` (rows,), covariance
    ``R`` (rows, rows) and the kind's model parameters by name (see :attr:`UpdateKind.params`);
    ``origin`` the surface location for kinds that use positions."""
    k = kind(name)
    z = np.atleast_1d(np.asarray(z, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if z.ndim != 1 or z.size not in k.sizes or R.shape != (z.size, z.size):
        raise ValueError(f"{name}: z {z.shape} and R {R.shape} must be (rows,) and (rows, rows) with rows in {k.sizes}")
    if set(params) != set(k.params):
        raise ValueError(f"{name}: model parameters {sorted(params)} must be {list(k.params)}")
    aux = np.array([float(params[p]) for p in k.params])
    h = functools.partial(k.model, aux=aux, origin=origin, rows=z.size)
    return Update(name, z, R, h, np.array(k.angles[:z.size], bool))


# --------------------------------------------------------------------------
# the MD error as a filter state
# --------------------------------------------------------------------------

def md_state_table(table: EpochTable, meas: Measurements, epochs, cfg):
    """The updates of ``table`` for a filter that carries the MD error as a state, and their sensitivity to it.

    The rig's MD error ``e`` (a Gauss-Markov error of ``cfg.md_sigma`` and
    ``cfg.md_corr_time``, :func:`mwd.aiding.md_errors`) enters the MD-based
    updates linearly, ``z = h(x) + g e``, to first order:

    * station coordinates, the path at the measured depth ``MD + e``: ``g = t_s``,
      the unit tool axis (North, East, TVD) of the station's survey;
    * CUPT, ``pos - MCM`` with the MCM from the station's coordinates (which carry
      ``t_s e``) over the measured depth since (where ``e`` cancels), so that the true
      state gives ``-t_s e`` against the measured zero: ``g = t_s``;
    * velocity from MD differences over an epoch, ``(e_k - e_(k-1)) / T = -e_k / tau``
      plus the driving noise: ``g = -1 / tau`` on the along-hole row (body y, or the speed).

    With the MD error a state, the MD part of the station and CUPT noise
    (:func:`mwd.aiding.mcm_position_sigma`) is the state's. What is left: for a
    station, ``cfg.position_floor`` per axis (the MCM coordinates' own error); for
    a CUPT, whose MCM runs from the station over the depth drilled since, the
    reading noise of the two depths, ``sqrt(2) cfg.md_white`` per axis.

    Parameters
    ----------
    table : EpochTable
        :func:`tabulate` of ``meas`` at ``epochs`` for ``cfg``.
    meas : mwd.aiding.Measurements
    epochs : (n,) int array
    cfg : mwd.aiding.AidingConfig

    Returns
    -------
    EpochTable
        A copy of ``table`` with the station and CUPT noise without the MD error.
    (n, K, MAX_ROWS) array
        ``g``, the derivative of each kind's model by the MD error (m/m for
        positions, 1/s for velocities), zero where a kind has no update.
    """
    epochs = np.asarray(epochs, dtype=np.int64)
    n = epochs.size
    G = np.zeros((n, N_KINDS, MAX_ROWS))
    r = table.r.copy()
    aux = table.aux.copy()
    s = np.clip(np.asarray(meas.station_id)[epochs], 0, None)
    t_s = direction_nev(np.asarray(meas.station_inc)[s], np.asarray(meas.station_azi)[s])
    floor2 = cfg.position_floor ** 2
    st = table.avail[:, STATION]
    G[st, STATION] = t_s[st]
    r[st, STATION] = floor2
    cu = table.avail[:, CUPT]
    G[cu, CUPT] = t_s[cu]
    r[cu, CUPT] = 0.0
    aux[cu, CUPT, 6] = 0.0  # the MCM's MD sigma
    aux[cu, CUPT, 7] = math.sqrt(2.0) * cfg.md_white  # in place of the MCM's floor
    ve = table.avail[:, VELOCITY]
    G[ve, VELOCITY, 1 if table.rows[VELOCITY] == 3 else 0] = -1.0 / cfg.md_corr_time
    return EpochTable(table.avail, table.z, r, aux, table.rows, table.angles), G


# --------------------------------------------------------------------------
# the error a stop's headings share as a filter state
# --------------------------------------------------------------------------

def heading_bias_table(table: EpochTable, meas: Measurements, epochs, cfg, white):
    r"""The stationary heading updates for a filter that carries the error a stop's headings share, and the resets.

    The magnetometer headings of one stop (``heading_mode="epoch"``) share
    one error ``b``: the magnetometers' biases and scale factors and the
    accelerometers' constant errors, which tilt the computed frame, act on
    the same attitude and field in every second of the stop. As a filter
    state (:class:`mwd.filters.Augmentation`) ``b`` is a random constant,
    new at each stop (its transition factor 0 at the first epoch of each new
    ``meas.station_id``), of the stop's heading standard deviation
    ``sigma_s`` (``meas.heading_sigma``, from the sensor model with
    ``heading_sigma_from_sensors``, else ``cfg.heading_sigma``):

    .. math:: z = h(x) + b + w = h(x) + g\,a, \quad g = \sigma_s / \sigma_0

    with the state ``a = b \sigma_0 / \sigma_s`` of the fixed prior
    ``sigma_0 = cfg.heading_sigma``, so that one state serves stops of
    different ``sigma_s``. What is left, ``w``, is the white noise of the
    epoch's averaged readings: ``white`` = (magnetometers in nT,
    accelerometers in m/s^2, per axis) through the heading's gradients at the
    epoch's readings (:func:`mwd.interference.heading_gradient`, and central
    differences of :func:`mwd.interference.heading` in the specific force),
    ``var w = |J_B|^2 white_B^2 + |J_f|^2 white_f^2``. That variance replaces
    the tabulated one (which with ``heading_per_stop`` spreads the shared
    error over the stop's headings). The headings while drilling
    (``heading_while_drilling``) keep theirs and do not see ``b``.

    Parameters
    ----------
    table : EpochTable
        :func:`tabulate` of ``meas`` at ``epochs`` for ``cfg``.
    meas : mwd.aiding.Measurements
        With the epoch readings ``epoch_f_b``, ``epoch_B_b``.
    epochs : (n,) int array
    cfg : mwd.aiding.AidingConfig
    white : (float, float)
        Standard deviations of an epoch's averaged magnetometer (nT) and
        accelerometer (m/s^2) readings, per axis; not both zero.

    Returns
    -------
    EpochTable
        A copy of ``table`` with the stationary heading rows' noise the white part.
    (n, K, MAX_ROWS) array
        ``g`` (dimensionless) on the stationary heading rows, zero elsewhere.
    (n,) bool array
        The epochs at which a new stop's error starts.
    """
    from .interference import heading, heading_gradient  # noqa: PLC0415

    epochs = np.asarray(epochs, dtype=np.int64)
    n = epochs.size
    if cfg.heading_mode != "epoch":
        raise ValueError(f"heading_bias_state: heading_mode {cfg.heading_mode!r} gives one heading per stop, which "
                         "carries the stop's error alone; the state needs heading_mode 'epoch'")
    w_B, w_f = (float(w) for w in white)
    if not (w_B > 0 or w_f > 0):
        raise ValueError(f"heading_bias_state: heading_white {tuple(white)!r} leaves the headings no noise of their "
                         "own; give the readings' white noise (nT, m/s^2)")
    if meas.epoch_f_b is None or meas.epoch_B_b is None:
        raise ValueError("heading_bias_state: the measurements carry no epoch readings "
                         "(mwd.aiding.make_measurements keeps them)")
    G = np.zeros((n, N_KINDS, MAX_ROWS))
    r = table.r.copy()
    drilling = (np.asarray(meas.mode) == DRILLING)[epochs]
    on = table.avail[:, HEADING] & ~drilling
    stop = np.asarray(meas.station_id)[epochs]
    sigma0 = float(cfg.heading_sigma)
    if on.any():
        sig = np.full(n, sigma0) if meas.heading_sigma is None else \
            np.asarray(meas.heading_sigma, float)[np.clip(stop, 0, None)]
        G[on, HEADING, 0] = sig[on] / sigma0
        f = np.asarray(meas.epoch_f_b, float)[epochs][on]
        B = np.asarray(meas.epoch_B_b, float)[epochs][on]
        vi = cfg.vertical_inclination
        J_B = heading_gradient(f, B, vi)
        h0, _ = heading(f, B, vi)
        J_f = np.empty_like(f)
        step = 1e-4
        for i in range(3):
            d = np.zeros(3)
            d[i] = step
            hp, _ = heading(f + d, B, vi)
            hm, _ = heading(f - d, B, vi)
            J_f[:, i] = 0.5 * (wrap_pi(hp - h0) - wrap_pi(hm - h0)) / step
        r[on, HEADING, 0] = np.sum(J_B**2, axis=1) * w_B**2 + np.sum(J_f**2, axis=1) * w_f**2
    reset = np.r_[False, stop[1:] != stop[:-1]]
    return EpochTable(table.avail, table.z, r, table.aux, table.rows, table.angles), G, reset
