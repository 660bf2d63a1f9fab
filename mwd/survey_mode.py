"""The survey without the truth: station coordinates from the tool's own surveys (``station_coordinates: survey``).

The thesis feeds the filter the *true* path at the measured depth as station
coordinates (:mod:`mwd.aiding`); a real tool has no true path. With
``aiding.station_coordinates: survey`` a scenario runs as a tool would:

* **the chain.** Each station's survey is the filter's own attitude: its
  inclination and azimuth (:func:`mwd.attitude.inc_azi_tf_from_C_bn` rules)
  at the last epoch of the stop, just before drilling resumes (the state the
  filter carries into the next course). Minimum curvature chains these
  surveys from the tie-on (the wellhead, the one point known) with the
  measured depths: the station coordinates the station CUPT is given at the
  next stop and the start of the between-station CUPT (thesis §5.2.5,
  methods 1 and 2). At the station epoch of a stop (one second after the
  tool comes to rest) the coordinates come from the attitude at arrival,
  the epoch before; when the stop ends they are recomputed with the
  attitude at departure. The measurement thus depends on the filter's past
  estimate, a feedback computed inside the run loop: the filter loops of
  :func:`mwd.filters.run_filter` end a chunk of the compiled kernel at each
  epoch where a coordinate is needed and call :meth:`SurveyChain.before`.
  Nothing of the reference reaches the aiding: the station coordinates,
  inclinations, azimuths and their standard deviations in the
  :class:`mwd.aiding.Measurements` are NaN until the chain fills them.
* **the errors every magnetic survey shares**, drawn once per run from the
  terms of an ISCWSA model (:mod:`mwd.iscwsa`; one group at a time can be
  switched off, ``survey.terms``): the geomagnetic reference (the model's
  declination terms, AZ and DBH; global and systematic ones enter the
  reference field the tool uses, :meth:`SharedDraw.reference`, random ones
  each station's headings), the axial drill-string interference (AMIL,
  added along the tool axis to the magnetometer readings,
  :meth:`SharedDraw.interference`), sag and misalignment (the sensor axis
  off the hole's, :func:`mwd.iscwsa.axis_offsets`: the survey's inclination
  and azimuth are those of the tilted axis, :func:`mwd.iscwsa.tilted_axis`)
  and the depth (:func:`mwd.iscwsa.measured_depth`: the reference error
  ``DREF`` per station, the scale ``DSF MD`` and the stretch ``DST MD TVD``,
  added to the encoder's Gauss-Markov error and reading noise of
  :func:`mwd.aiding.md_errors`). The reference error of a station changes in
  the first half second of its stop, where no depth rate is used.
* **the station-only MWD survey of the same run** (:func:`mwd_from_run`):
  at each station the run's own accelerometer and magnetometer readings,
  averaged over the heading window of :mod:`mwd.aiding`, give the
  inclination and magnetic azimuth of eqs. 1.1-1.3; the reference
  declination, the station's random declination, sag and misalignment are
  added; minimum curvature chains them with the same measured depths. The
  INS and the MWD survey of one seed share every sensor, reference and
  depth error.

Reported covariances (what each method would put on an anti-collision
plot): the MWD survey's is the ISCWSA model's, evaluated by
:func:`mwd.iscwsa.simulate_stations` along the planned stations with the
scenario's sensors (:func:`model_covariance`); the INS's is its own
attitude uncertainty chained by minimum curvature
(:func:`chain_covariance`, with the covariances between the stations'
attitude errors from the forward filter's or the smoother's recursion) plus
the model's covariance of the shared terms alone.

Units: SI, radians; positions North, East, TVD (m) from the wellhead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import iscwsa
from .aiding import Measurements, mcm_position_sigma
from .kinematics import DRILLING
from .magnetics import MagneticField, survey_from_readings
from .survey import direction_nev, dogleg, ratio_factor
from .units import wrap_2pi

#: values of ``aiding.station_coordinates``
STATION_COORDINATES = ("truth", "survey")
#: the ISCWSA budget groups of the errors every magnetic survey shares (``survey.terms``)
SHARED_GROUPS = ("declination", "axial interference", "sag", "misalignment", "depth")
#: keys of a scenario's ``survey`` section
SURVEY_KEYS = ("error_model", "terms")
#: the three survey solutions of a survey-mode run
METHODS = ("stations", "forward", "smoothed")
#: ENU to North, East, Vertical down
ENU_TO_NEV = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: kind codes of the station and between-station CUPT in :data:`mwd.updates.KINDS`
_CUPT, _STATION = 1, 3


@dataclass(frozen=True)
class SurveyConfig:
    """The shared errors of a survey-mode run: the ISCWSA model they come from and the groups drawn.

    Attributes
    ----------
    error_model : str
        A model of :data:`mwd.iscwsa.MODEL_FILES` (or a term table path).
    terms : tuple of str
        The groups of :data:`SHARED_GROUPS` drawn; a group left out is off.
    """

    error_model: str = "ISCWSA MWD Rev5.11"
    terms: tuple = SHARED_GROUPS

    def __post_init__(self):
        for t in self.terms:
            if t not in SHARED_GROUPS:
                raise ValueError(f"terms: {t!r} is not one of {', '.join(SHARED_GROUPS)}")

    def model(self) -> iscwsa.ErrorModel:
        """The model's terms of the groups drawn (no sensor and no XCL term)."""
        m = iscwsa.load_error_model(self.error_model)
        keep = tuple(t for t in m.terms if t.group in self.terms)
        return iscwsa.ErrorModel(m.name, keep, m.tortuosity, m.source)


def survey_from_node(node):
    """Parse a scenario's ``survey`` section (a :class:`mwd.config.Node`): :class:`SurveyConfig` (defaults when
    missing). ``error_model``: a model name of :data:`mwd.iscwsa.MODEL_FILES`; ``terms``: a list of
    :data:`SHARED_GROUPS`."""
    if node.missing:
        return SurveyConfig()
    node.mapping(SURVEY_KEYS)
    name = node["error_model"].choice(tuple(iscwsa.MODEL_FILES), SurveyConfig.error_model)
    terms = SHARED_GROUPS
    if not node["terms"].missing:
        terms = []
        for t in node["terms"].items("a list of shared error groups"):
            g = t.choice(SHARED_GROUPS)
            if g in terms:
                t.fail(f"{g} is listed twice")
            terms.append(g)
        terms = tuple(terms)
    return SurveyConfig(name, terms)


def shared_seed(seed):
    """The seed sequence of a run's shared survey errors: the fourth child of ``SeedSequence(seed)`` (the sensor
    errors, the aiding and the reference field of :func:`mwd.scenarios.run` are the first three)."""
    return np.random.SeedSequence(int(seed)).spawn(4)[3]


# --------------------------------------------------------------------------
# the shared errors of one run
# --------------------------------------------------------------------------

@dataclass
class SharedDraw:
    """One run's draw of the shared terms.

    Attributes
    ----------
    model : mwd.iscwsa.ErrorModel
        The terms drawn.
    draws : dict
        ``source -> (term, values (1, n or 1, k))`` as :mod:`mwd.iscwsa` draws them (magnitude times a
        unit normal; ``n`` stations for a random term).
    field : MagneticField
        The true field at the site (the DBH terms are divided by its horizontal part).
    """

    model: iscwsa.ErrorModel
    draws: dict
    field: MagneticField

    def total(self, weighting, station=None):
        """Sum of the draws of one weighting family: (n,) per station, or (1,) when every term is per run;
        ``station`` (m,) int picks stations (a per-run value broadcasts)."""
        out = np.zeros(1)
        for t, x in self.draws.values():
            if t.weighting == weighting:
                v = x[0, :, 0]
                if station is not None and v.size > 1:
                    v = v[station]
                out = out + v
        return out

    def _total_of(self, weighting, per_station):
        out = 0.0
        for t, x in self.draws.values():
            if t.weighting == weighting and t.per_station == per_station:
                out = out + x[0, :, 0]
        return out

    @property
    def declination_run(self):
        """The declination error of the whole run (rad): the global and systematic AZ and DBH terms."""
        return float(np.sum(self._total_of("AZ", False)) + np.sum(self._total_of("DBH", False))
                     / self.field.horizontal)

    def declination_station(self, n):
        """The random declination error of each of ``n`` stations (rad): the random AZ and DBH terms."""
        v = self._total_of("AZ", True) + self._total_of("DBH", True) / self.field.horizontal
        return np.broadcast_to(np.asarray(v, float), (n,)).copy() if np.size(v) > 1 else np.zeros(n)

    @property
    def amil(self):
        """The axial interference (nT)."""
        return float(np.sum(self.total("AMIL")))

    def reference(self, field_: MagneticField) -> MagneticField:
        """The reference field the tool uses: ``field_`` with the run's declination error added."""
        return MagneticField(field_.declination + self.declination_run, field_.dip, field_.total)

    def interference(self, base=None):
        """The run's drill-string interference: ``base`` (:class:`mwd.interference.Interference` or None)
        with the axial interference added to every BHA's axial field; None when both are nothing."""
        from .interference import Interference

        a = self.amil
        if base is None:
            return Interference.constant(a) if a != 0.0 else None
        return Interference(base.starts, tuple(v + a for v in base.axial), base.cross)

    def axis_offsets(self, inc, tf):
        """High-side and right-side angles (rad) of the sensor axis at stations of inclination ``inc`` and
        toolface ``tf`` (n,): :func:`mwd.iscwsa.axis_offsets` of the draw."""
        return iscwsa.axis_offsets(np.asarray(inc, float), np.asarray(tf, float), self.total)

    def depth_error(self, md, tvd, station):
        """The depth terms' error (m) at MDs ``md`` and TVDs ``tvd`` (m), ``station`` the station whose
        reference error applies (int array, like ``md``)."""
        md = np.asarray(md, float)
        return iscwsa.measured_depth(md, np.asarray(tvd, float),
                                     lambda w: self.total(w, station) if w == "DREF" else self.total(w)) - md


def draw_shared(cfg: SurveyConfig, n_stations, field_: MagneticField, seed) -> SharedDraw:
    """The shared terms of one run with ``n_stations`` stations, drawn from :func:`shared_seed` of ``seed``.

    Each physical source draws from a stream of its own (keyed by its name), so that a group switched off
    leaves every other source's draw of the same seed as it was: runs with and without a group pair up.
    """
    import zlib

    model = cfg.model()
    base = shared_seed(seed)
    draws = {}
    for t in model.terms:
        if t.source in draws:
            continue
        sub = iscwsa.ErrorModel(model.name, tuple(x for x in model.terms if x.source == t.source))
        ss = np.random.SeedSequence(base.entropy, spawn_key=base.spawn_key + (zlib.crc32(t.source.encode()),))
        draws.update(iscwsa._draw(sub, 1, int(n_stations), np.random.default_rng(ss)))
    return SharedDraw(model, draws, field_)


# --------------------------------------------------------------------------
# the measurements of a survey-mode run
# --------------------------------------------------------------------------

def _stop_windows(ref, meas, cfg):
    """Sample windows ``(i0, i1)`` of each stop's heading average (as :func:`mwd.aiding.make_measurements`)."""
    st = ref.stations
    out = []
    for j in range(len(st)):
        t0 = st.t_start_s.iloc[j] + cfg.heading_delay
        t1 = min(t0 + cfg.heading_average, st.t_end_s.iloc[j] - 1.0)
        out.append(tuple(np.searchsorted(ref.t, [t0, t1])))
    return out


def true_station_attitude(ref):
    """True inclination and gravity toolface (rad) of each station at the start of its stop: where the
    simulated sag and misalignment act (the truth side of the simulation, never shown to the tool)."""
    from .attitude import inc_azi_tf_from_C_bn

    k = np.minimum(np.searchsorted(ref.t, ref.stations.t_start_s.to_numpy()), len(ref) - 1)
    inc, _, tf = inc_azi_tf_from_C_bn(ref.C_bn(k))
    return inc, tf


def apply(meas: Measurements, ref, draw: SharedDraw, survey_m, cfg) -> Measurements:
    """The measurements of a survey-mode run, from those of :func:`mwd.aiding.make_measurements`.

    The depth terms are added to the epoch MDs, the MD rate and the station MDs; each station's random
    declination to its headings; the station coordinates, inclinations, azimuths and standard deviations
    are blanked (NaN) and a :class:`SurveyChain` is attached (``meas.survey``) to fill them in the run.
    ``cfg`` is the aiding configuration.
    """
    from dataclasses import replace

    st = ref.stations
    n_st = len(st)
    t_start = st.t_start_s.to_numpy()
    # the station whose depth reference applies at each sample: from half a second into its stop
    sid = np.clip(np.searchsorted(t_start + 0.5, ref.t, side="right") - 1, 0, None)
    tvd = ref.h[0] - ref.h
    e_full = draw.depth_error(ref.md, tvd, sid)
    k = meas.k
    step = int(round(ref.rate_hz / cfg.update_rate))
    md = meas.md + e_full[k]
    speed = meas.speed + (e_full[k] - e_full[k - step]) / (step * ref.dt)
    s_k = np.minimum(np.searchsorted(ref.t, t_start), len(ref) - 1)
    s_md = meas.station_md + draw.depth_error(ref.md[s_k], tvd[s_k], np.arange(n_st))
    dec_s = draw.declination_station(n_st)
    heading = wrap_2pi(meas.heading + dec_s)
    e_head = meas.epoch_heading
    if e_head is not None:
        sid_e = np.clip(meas.station_id, 0, None)
        e_head = np.where(np.isfinite(e_head), wrap_2pi(e_head + dec_s[sid_e]), np.nan)
    inc_t, tf_t = true_station_attitude(ref)
    d_high, d_right = draw.axis_offsets(inc_t, tf_t)
    d_high = np.broadcast_to(d_high, (n_st,)).copy()
    d_right = np.broadcast_to(d_right, (n_st,)).copy()
    nan3 = np.full((n_st, 3), np.nan)
    out = replace(meas, md=md, speed=speed, station_md=s_md, station_pos=nan3, station_sigma=nan3.copy(),
                  station_inc=np.full(n_st, np.nan), station_azi=np.full(n_st, np.nan), heading=heading,
                  epoch_heading=e_head)
    tie_md = float(survey_m.md[0])
    tie = np.asarray(survey_m.at(np.array([tie_md]))[2][0], float)
    out.survey = SurveyChain(out, tie, tie_md, d_high, d_right, dec_s, cfg.md_sigma, cfg.position_floor)
    return out


def _tool_angles(q):
    from ._kernels.filters import tool_angles_batch

    inc, azi, _ = tool_angles_batch(np.ascontiguousarray(np.atleast_2d(q), dtype=float))
    return inc, azi


class SurveyChain:
    """The minimum-curvature chain of a run's own station surveys, filled in while the filter runs.

    Parameters
    ----------
    meas : Measurements
        The survey-mode measurements (:func:`apply`).
    tie : (3,) array
        North, East, TVD (m) of the tie-on, at MD ``tie_md`` (m).
    d_high, d_right : (s,) arrays
        Sag and misalignment of each station (rad, :meth:`SharedDraw.axis_offsets`).
    dec_station : (s,) array
        Each station's random declination error (rad), for :func:`mwd_from_run`.
    md_sigma, floor : float
        The MD sigma and the position floor (m) of the coordinates' standard deviations
        (:func:`mwd.aiding.mcm_position_sigma`).

    Attributes
    ----------
    inc, azi : (s,) arrays
        Each station's survey (rad, NaN until the chain reaches it).
    pos : (s, 3) array
        Its coordinates (m).
    arrival, departure : (s,) int arrays
        Epoch of the station update (-1: none) and first drilling epoch after the stop (-1: none).
    """

    def __init__(self, meas, tie, tie_md, d_high, d_right, dec_station, md_sigma, floor):
        self.meas = meas
        self.tie = np.asarray(tie, float)
        self.tie_md = float(tie_md)
        self.d_high, self.d_right = np.asarray(d_high, float), np.asarray(d_right, float)
        self.dec_station = np.asarray(dec_station, float)
        self.md_sigma, self.floor = float(md_sigma), float(floor)
        n = meas.station_md.size
        self.inc = np.full(n, np.nan)
        self.azi = np.full(n, np.nan)
        self.pos = np.full((n, 3), np.nan)
        self.arrival = np.asarray(meas.station_epoch, int).copy()
        drilling = np.asarray(meas.mode) == DRILLING
        sid = np.asarray(meas.station_id)
        dep = np.full(n, -1)
        for s in range(n):
            j = np.nonzero(drilling & (sid == s))[0]
            if j.size:
                dep[s] = j[0]
        self.departure = dep
        self.hooks = {}
        for s in range(n):
            for kind, j in (("arrival", self.arrival[s]), ("departure", dep[s])):
                if j >= 0:
                    self.hooks.setdefault(int(j), []).append((kind, s))

    def cuts(self, epochs):
        """Local indices (into the run's ``epochs``) of the epochs at which :meth:`before` must run."""
        pos = {int(j): i for i, j in enumerate(epochs)}
        return sorted(pos[j] for j in self.hooks if j in pos)

    def survey_of(self, s, q):
        """The survey of station ``s`` from the attitude quaternion ``q`` (4,): inclination and azimuth (rad) of
        the sensor axis turned by the station's sag and misalignment."""
        inc, azi = _tool_angles(q)
        i_s, a_s = iscwsa.tilted_axis(inc, azi, self.d_high[s:s + 1], self.d_right[s:s + 1])
        return float(i_s[0]), float(wrap_2pi(a_s[0]))

    def _step(self, s, inc, azi):
        """Coordinates of station ``s`` from station ``s - 1`` (or the tie-on) with survey ``inc``, ``azi``."""
        md = self.meas.station_md
        if s == 0:
            return self.tie + (md[0] - self.tie_md) * direction_nev(inc, azi)
        i1, a1 = self.inc[s - 1], self.azi[s - 1]
        b = float(dogleg(i1, a1, inc, azi))
        return self.pos[s - 1] + 0.5 * (md[s] - md[s - 1]) * float(ratio_factor(b)) * (
            direction_nev(i1, a1) + direction_nev(inc, azi))

    def _sigma(self, s, inc, azi):
        if s == 0:
            i1, a1 = inc, azi
        else:
            i1, a1 = self.inc[s - 1], self.azi[s - 1]
        b = np.asarray(dogleg(i1, a1, inc, azi))
        return mcm_position_sigma(i1, a1, inc, azi, b, self.md_sigma, self.floor)

    def before(self, a, epochs, q, tab):
        """Before epoch ``epochs[a]`` of the run: the coordinates needed from there, from the attitude ``q`` (4,)
        the filter holds (its estimate at the epoch before), written into the run's :class:`mwd.updates.EpochTable`
        ``tab`` (rows indexed like ``epochs``)."""
        j = int(epochs[a])
        for kind, s in self.hooks.get(j, ()):
            inc, azi = self.survey_of(s, q)
            p = self._step(s, inc, azi)
            sig2 = self._sigma(s, inc, azi) ** 2
            if kind == "arrival":
                if tab.avail[a, _STATION]:
                    tab.z[a, _STATION, :3] = p
                    tab.r[a, _STATION, :3] = sig2
                continue
            self.inc[s], self.azi[s], self.pos[s] = inc, azi, p
            sid = np.asarray(self.meas.station_id)[epochs[a:]]
            rows = a + np.nonzero((sid == s) & tab.avail[a:, _CUPT])[0]
            tab.aux[rows, _CUPT, 0] = inc
            tab.aux[rows, _CUPT, 1] = azi
            tab.aux[rows, _CUPT, 3:6] = p
            tab.r[rows, _CUPT, :3] = sig2

    def survey_epochs(self, epochs):
        """Local indices (into ``epochs``) of the epoch whose estimate is each station's survey: the epoch before
        its departure (the last epoch of the run for a station with none)."""
        pos = {int(j): i for i, j in enumerate(epochs)}
        out = np.empty(self.departure.size, int)
        for s, d in enumerate(self.departure):
            out[s] = pos[int(d)] - 1 if d >= 0 and int(d) in pos else len(epochs) - 1
        if np.any(out < 0):
            raise ValueError("survey: a station's survey epoch is before the run's first epoch")
        return out

    def listing(self, q):
        """The chain of surveys from attitudes ``q`` (s, 4), one per station: ``inc, azi`` (s,) and NEV ``pos``
        (s, 3), computed as :meth:`before` computes them."""
        saved = self.inc.copy(), self.azi.copy(), self.pos.copy()
        try:
            for s in range(len(q)):
                inc, azi = self.survey_of(s, q[s])
                p = self._step(s, inc, azi)
                self.inc[s], self.azi[s], self.pos[s] = inc, azi, p
            return self.inc.copy(), self.azi.copy(), self.pos.copy()
        finally:
            self.inc, self.azi, self.pos = saved


def chunk_ranges(n, size, chain=None, epochs=None):
    """``[a, b)`` ranges of at most ``size`` epochs over ``n`` epochs, also cut at the epochs where ``chain``
    (a :class:`SurveyChain` or None) needs the filter's state; with no chain ``range(0, n, size)``'s."""
    edges = set(range(0, n, size))
    if chain is not None:
        edges |= {c for c in chain.cuts(epochs) if 0 <= c < n}
    edges = sorted(edges)
    return list(zip(edges, edges[1:] + [n]))


# --------------------------------------------------------------------------
# the station-only MWD survey of the same run, and the true stations
# --------------------------------------------------------------------------

def mwd_from_run(ref, f_b, B_b, meas: Measurements, field_: MagneticField, cfg):
    """The station-only MWD survey of a survey-mode run, from its own readings (no INS).

    At each stop the readings averaged over the heading window (``cfg``: an
    :class:`mwd.aiding.AidingConfig`), eqs. 1.1-1.3, the reference declination
    of ``field_`` plus the station's random declination, the station's sag and
    misalignment; minimum curvature with the run's station MDs from the tie-on.

    Returns
    -------
    inc, azi : (s,) arrays (rad); pos : (s, 3) array (m)
    """
    chain = meas.survey
    n = meas.station_md.size
    inc = np.empty(n)
    azi_m = np.empty(n)
    for s, (i0, i1) in enumerate(_stop_windows(ref, meas, cfg)):
        fb = f_b[max(i0 - 1, 0):i1 - 1].mean(axis=0)
        bb = B_b[i0:i1].mean(axis=0)
        i, a, _ = survey_from_readings(fb, bb)
        inc[s], azi_m[s] = float(i), float(a)
    azi = wrap_2pi(azi_m + field_.declination + chain.dec_station)
    inc_s, azi_s = iscwsa.tilted_axis(inc, azi, chain.d_high, chain.d_right)
    azi_s = wrap_2pi(azi_s)
    start = chain.tie + (meas.station_md[0] - chain.tie_md) * direction_nev(inc_s[0], azi_s[0])
    return inc_s, azi_s, iscwsa.mcm_positions(meas.station_md, inc_s, azi_s, start)


def true_stations(ref, survey_m):
    """True MD (m) and North, East, TVD (m) of the run's stations (the reference path at the stops)."""
    md = ref.stations.md_m.to_numpy()
    return md, survey_m.at(np.clip(md, survey_m.md[0], survey_m.md[-1]))[2]


# --------------------------------------------------------------------------
# reported covariances
# --------------------------------------------------------------------------

def attitude_cross_covariance(mom, idx, smoothed_cov=None):
    """Covariances (s, s, 3, 3) between the attitude errors (ENU, rad^2) at the epochs ``idx`` (s,) of a run.

    Forward (``smoothed_cov`` None): the error of the filter at epoch ``l`` is
    ``(I - K_l H_l) Phi_l`` times the one before plus noise, and
    ``I - K_l H_l = P_l|l P_l|l-1^-1``, so ``Cov(e_j, e_i) = prod_{l=i+1..j}
    (P_l|l P_l|l-1^-1 Phi_l) P_i|i`` for ``i <= j``. Smoothed: ``Cov(e_i, e_j) =
    G_i ... G_{j-1} P^s_j`` (Rauch et al. 1965) with the smoother gains ``G_k =
    P_k|k Phi_k+1^T P_k+1|k^-1`` and ``smoothed_cov`` (n, 15, 15). ``mom``: the
    :class:`mwd.smoother.ForwardMoments` of an EKF run (``link_kind`` transition) or of a UKF run (``link_kind``
    cross: the sigma points' cross-covariance ``C_l = P_l-1|l-1 Phi_l^T`` of the unscented prediction, which
    gives the statistically linearized ``Phi_l = C_l^T P_l-1|l-1^-1`` and ``G_k = C_k+1 P_k+1|k^-1``).
    """
    if mom.link_kind not in ("transition", "cross"):
        raise ValueError(f"attitude_cross_covariance: link_kind {mom.link_kind!r} is not transition or cross")
    cross = mom.link_kind == "cross"
    idx = np.asarray(idx, int)
    order = np.argsort(idx, kind="stable")
    srt = idx[order]
    s = idx.size
    A = slice(6, 9)
    C = np.zeros((s, s, 3, 3))
    X = np.zeros((s, 15, 15))
    if smoothed_cov is None:
        active = 0
        for l in range(srt[0], srt[-1] + 1):
            if l > srt[0] and active:
                phi = np.linalg.solve(mom.P_filt[l - 1], mom.link[l]).T if cross else mom.link[l]
                M = mom.P_filt[l] @ np.linalg.solve(mom.P_pred[l], phi)
                X[:active] = M @ X[:active]
            while active < s and srt[active] == l:
                X[active] = mom.P_filt[l]
                active += 1
            for a in np.nonzero(srt == l)[0]:
                C[a, :active] = X[:active, A, A]
    else:
        first = s
        for k in range(srt[-1], srt[0] - 1, -1):
            if k < srt[-1] and first < s:
                rhs = mom.link[k + 1].T if cross else mom.link[k + 1] @ mom.P_filt[k]  # C_k+1^T
                G = np.linalg.solve(mom.P_pred[k + 1], rhs).T
                X[first:] = G @ X[first:]
            while first > 0 and srt[first - 1] == k:
                first -= 1
                X[first] = smoothed_cov[k]
            for a in np.nonzero(srt == k)[0]:  # X[b] = Cov(e_a, e_b): C[b, a] = Cov(e_b, e_a) its transpose
                C[first:, a] = np.swapaxes(X[first:, A, A], 1, 2)
    # both branches filled C[a, b] = Cov(e_a, e_b) for a >= b (sorted order): the upper triangle is its transpose
    C = np.where(np.arange(s)[:, None, None, None] >= np.arange(s)[None, :, None, None], C,
                 np.swapaxes(C, 0, 1).swapaxes(2, 3))
    inv = np.empty(s, int)
    inv[order] = np.arange(s)
    return C[np.ix_(inv, inv)]


def _skew(v):
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2)


def chain_covariance(md, inc, azi, cov_att_enu, tie_md):
    """NEV position covariance (s, 3, 3) at each station of a chain from its attitude errors' covariances.

    A station's direction ``t`` (NEV) errs by ``phi x t`` for an attitude error ``phi``; minimum curvature
    adds ``w_k t_k`` with ``w_k`` half the courses on either side of station ``k`` (the ratio factor's
    change left out), so the position of station ``n`` errs by ``sum_k w_k^(n) (phi_k x t_k)``.
    ``cov_att_enu`` (s, s, 3, 3): :func:`attitude_cross_covariance`; ``md`` (s,) the stations' MDs,
    ``tie_md`` the tie-on's (m).
    """
    md = np.asarray(md, float)
    s = md.size
    t = direction_nev(np.asarray(inc, float), np.asarray(azi, float))
    C = ENU_TO_NEV @ cov_att_enu @ ENU_TO_NEV.T
    B = -_skew(t)  # d(direction) / d(phi_nev)
    BC = np.einsum("aij,abjk,blk->abil", B, C, B)
    dmd = np.diff(md)
    out = np.empty((s, 3, 3))
    for n in range(s):
        w = np.zeros(s)
        w[0] = md[0] - tie_md
        if n > 0:
            w[:n] += 0.5 * dmd[:n]
            w[1:n + 1] += 0.5 * dmd[:n]
        out[n] = np.einsum("a,b,abij->ij", w[:n + 1], w[:n + 1], BC[:n + 1, :n + 1])
    return out


def planned_stations(scn):
    """True stations of a scenario's drilling schedule: MD, inclination, azimuth (m, rad) from its plan."""
    from .kinematics import motion_profile

    well = scn.plan.survey_m()
    md = motion_profile(float(well.md[0]), float(well.md[-1]), scn.schedule).stations["md_m"].to_numpy()
    inc, azi, _, _ = well.at(md)
    return md, inc, azi


#: model covariances already computed, by scenario hash and arguments
_MODEL_COV = {}


def model_covariance(scn, with_sensors, n_draws=500, seed=0):
    """The ISCWSA model's NEV covariance (s, 3, 3) at a scenario's stations for its shared terms (and with
    ``with_sensors`` its sensors' terms, :func:`mwd.iscwsa.table_5_1_sensor_terms`): the ellipse a survey
    company reports, by :func:`mwd.iscwsa.simulate_stations` with ``n_draws`` draws of seed ``seed``."""
    from .magnetics import field_at
    from .montecarlo import scenario_hash

    key = (scenario_hash(scn), bool(with_sensors), int(n_draws), int(seed))
    if key not in _MODEL_COV:
        model = (scn.survey or SurveyConfig()).model()
        if with_sensors:
            sens = iscwsa.table_5_1_sensor_terms(scn.model, 10.0, scn.schedule.rate_hz)
            model = iscwsa.ErrorModel(model.name, model.terms + sens, model.tortuosity, model.source)
        md, inc, azi = planned_stations(scn)
        if not model.terms:
            cov = np.zeros((md.size, 3, 3))
        else:
            sd = iscwsa.simulate_stations(md, inc, azi, field_at(scn.plan.surface, scn.date), model, int(n_draws),
                                          np.random.default_rng(int(seed)))
            cov = sd.cov_nev()
        _MODEL_COV[key] = cov
    return _MODEL_COV[key].copy()


# --------------------------------------------------------------------------
# the three solutions of a run
# --------------------------------------------------------------------------

@dataclass
class SurveyResult:
    """The surveys of a survey-mode run: per method of :data:`METHODS` its listing and reported covariance.

    ``md`` (s,) the stations' measured MDs; ``truth`` (s, 3) their true NEV positions; ``solutions``
    ``method -> (inc (s,), azi (s,), pos (s, 3), cov (s, 3, 3))`` (rad, m, m^2).
    """

    md: np.ndarray
    md_true: np.ndarray
    truth: np.ndarray
    solutions: dict

    def errors(self, method):
        """NEV position errors (s, 3) of a method's survey (m)."""
        return self.solutions[method][2] - self.truth

    def frame(self):
        """``survey.csv`` rows of every solution (:func:`mwd.survey_table.survey_frame`)."""
        from .survey_table import SurveySolution, survey_frame

        return survey_frame([SurveySolution(m, self.md, *v) for m, v in self.solutions.items()])


def survey_result(res, methods=METHODS) -> SurveyResult:
    """The station-only MWD, the INS forward and (with a smoother run) the INS smoothed surveys of a survey-mode
    :class:`mwd.scenarios.Result`, with their reported covariances."""
    scn, meas, ref = res.scenario, res.measurements, res.ref
    chain = meas.survey
    if chain is None:
        raise ValueError("survey: the run is not in survey mode (aiding.station_coordinates: survey)")
    well = scn.plan.survey_m()
    md_true, truth = true_stations(ref, well)
    shared_cov = model_covariance(scn, False)
    sol = {}
    if "stations" in methods:
        inc, azi, pos = mwd_from_run(ref, res.measured.imu.f_b, res.measured.mag, meas, res.reference_field,
                                     meas.config)
        sol["stations"] = (inc, azi, pos, model_covariance(scn, True))
    est = res.estimates
    if est is not None and "forward" in methods:
        k0 = int(round(scn.alignment_s * ref.rate_hz))
        epochs = np.nonzero(meas.k > k0)[0]
        idx = chain.survey_epochs(epochs)
        for name, e in (("forward", est), ("smoothed", res.smoothed)):
            if e is None or name not in methods:
                continue
            inc, azi, pos = chain.listing(e.q[idx])
            own = np.full((idx.size, 3, 3), np.nan)
            if est.moments is not None:
                C = attitude_cross_covariance(est.moments, idx, None if name == "forward" else e.cov)
                own = chain_covariance(meas.station_md, inc, azi, C, chain.tie_md)
            sol[name] = (inc, azi, pos, own + shared_cov)
    return SurveyResult(meas.station_md.copy(), md_true, truth, sol)


def td_row(sr: SurveyResult):
    """One Monte Carlo row of a run's surveys at TD: per method the NEV error (m) and the reported NEV
    covariance's six terms (m^2), ``<method>_err_n`` ... ``<method>_cov_ne``."""
    row = {}
    for m, (inc, azi, pos, cov) in sr.solutions.items():
        e = pos[-1] - sr.truth[-1]
        for i, c in enumerate("n e v".split()):
            row[f"{m}_err_{c}"] = float(e[i])
        for (i, j), c in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), ("nn", "ee", "vv", "ne", "nv", "ev")):
            row[f"{m}_cov_{c}"] = float(cov[-1, i, j])
        row[f"{m}_inc_td"] = float(inc[-1])
        row[f"{m}_azi_td"] = float(azi[-1])
    return row


def station_rows(sr: SurveyResult, seed):
    """Per station and method: seed, station, MD (m), NEV error (m) and reported NEV sigmas (m)."""
    out = []
    for m, (inc, azi, pos, cov) in sr.solutions.items():
        e = pos - sr.truth
        out.append(pd.DataFrame({"seed": int(seed), "method": m, "station": np.arange(sr.md.size),
                                 "md_m": sr.md_true, "inc_rad": inc, "azi_rad": azi,
                                 "err_n": e[:, 0], "err_e": e[:, 1], "err_v": e[:, 2],
                                 "sigma_n": np.sqrt(cov[:, 0, 0]), "sigma_e": np.sqrt(cov[:, 1, 1]),
                                 "sigma_v": np.sqrt(cov[:, 2, 2])}))
    return pd.concat(out, ignore_index=True)


def inside_share(err_ne, cov_ne, k=iscwsa.K95_2D):
    """Share of draws whose horizontal error (d, 2) lies inside its own ellipse ``e^T C^-1 e <= k^2`` (d, 2, 2)."""
    e = np.asarray(err_ne, float)
    q = np.einsum("di,dij,dj->d", e, np.linalg.inv(np.asarray(cov_ne, float)), e)
    return float(np.mean(q <= k * k))


def binomial_interval(n, p=0.95, level=0.95):
    """The central ``level`` interval of the share of ``n`` Bernoulli(``p``) draws (the binomial quantiles)."""
    from scipy.stats import binom

    a = (1 - level) / 2
    return float(binom.ppf(a, n, p) / n), float(binom.ppf(1 - a, n, p) / n)


def hla_sigma(err_nev, inc, azi):
    """Sample 1-sigma high side, lateral, along hole and TVD (m) of NEV errors (d, 3) at direction ``inc``,
    ``azi`` (rad)."""
    from .attitude import borehole_frame_nev

    t, h, r = borehole_frame_nev(np.asarray(inc, float), np.asarray(azi, float))
    e = np.asarray(err_nev, float)
    return {"highside": float(np.std(e @ h, ddof=1)), "lateral": float(np.std(e @ r, ddof=1)),
            "along": float(np.std(e @ t, ddof=1)), "tvd": float(np.std(e[:, 2], ddof=1))}



# --------------------------------------------------------------------------
# Monte Carlo draws and their summary
# --------------------------------------------------------------------------

def stations_draw(scn, seed, shared=None):
    """One Monte Carlo draw of the station-only MWD survey (``--filter mwd-stations``) on the draws an INS run
    of ``seed`` has: :func:`mwd.scenarios.run` without a filter, then :func:`mwd_from_run`.

    Returns ``(row, stations)``: :func:`td_row` with ``seed``, ``positive_definite`` (True) and ``divergence``
    (empty), and :func:`station_rows`.
    """
    from .scenarios import STATIONS_ONLY, run

    res = run(scn, STATIONS_ONLY, seed=seed, shared=shared)
    sr = survey_result(res, ("stations",))
    row = {"seed": int(seed), **td_row(sr), "positive_definite": True, "divergence": ""}
    return row, station_rows(sr, seed)


def methods_in(draws):
    """The methods of :data:`METHODS` whose TD columns a table of draws has."""
    return [m for m in METHODS if f"{m}_err_n" in draws]


def td_errors(draws, method):
    """TD errors (d, 3) NEV (m) and reported covariances (d, 3, 3) (m^2) of one method in a table of draws."""
    e = draws[[f"{method}_err_{c}" for c in "nev"]].to_numpy(float)
    c = {k: draws[f"{method}_cov_{k}"].to_numpy(float) for k in ("nn", "ee", "vv", "ne", "nv", "ev")}
    cov = np.stack([np.stack([c["nn"], c["ne"], c["nv"]], -1), np.stack([c["ne"], c["ee"], c["ev"]], -1),
                    np.stack([c["nv"], c["ev"], c["vv"]], -1)], -2)
    return e, cov


def summary_table(draws) -> pd.DataFrame:
    """Per method at TD: the draws' 1-sigma high side, lateral, along hole and TVD (m), the mean reported
    1-sigma lateral and TVD (m), the share of draws inside their own 95 % horizontal ellipse and the binomial
    95 % interval of that share for the number of draws."""
    from .attitude import borehole_frame_nev

    rows = {}
    ok = draws[draws.positive_definite.astype(bool)] if "positive_definite" in draws else draws
    for m in methods_in(ok):
        e, cov = td_errors(ok, m)
        good = np.all(np.isfinite(e), axis=1)
        e, cov = e[good], cov[good]
        inc = float(np.mean(ok[f"{m}_inc_td"][good]))
        azi = float(np.angle(np.mean(np.exp(1j * ok[f"{m}_azi_td"][good]))))
        t, h, r = borehole_frame_nev(inc, azi)
        s = hla_sigma(e, inc, azi)
        has_cov = np.all(np.isfinite(cov[:, :2, :2]))
        inside = inside_share(e[:, :2], cov[:, :2, :2]) if has_cov else np.nan
        lo, hi = binomial_interval(len(e))
        rows[m] = {"draws": len(e), **s,
                   "reported_lateral": float(np.mean(np.sqrt(np.einsum("i,dij,j->d", r, cov, r)))),
                   "reported_tvd": float(np.mean(np.sqrt(cov[:, 2, 2]))),
                   "inside_95": inside, "interval_lo": lo, "interval_hi": hi}
    return pd.DataFrame.from_dict(rows, orient="index")


def interval_text(r) -> str:
    """A ``(value, lo, hi)`` triple (:func:`sigma_ratio`) as ``"value (lo–hi)"``, two decimals."""
    return f"{r[0]:.2f} ({r[1]:.2f}–{r[2]:.2f})"


def goal_verdict(intervals, limit) -> str:
    """Whether ratios ``(value, lo, hi)`` meet a goal of at most ``limit``: ``"yes"`` when every interval lies
    at or below it, ``"no"`` when one lies wholly above it, otherwise ``"within the interval"`` (the draws
    cannot tell)."""
    if all(r[2] <= limit for r in intervals):
        return "yes"
    if any(r[1] > limit for r in intervals):
        return "no"
    return "within the interval"


def coverage_text(row, label) -> str:
    """One method's row of :func:`summary_table` whose share inside its 95 % ellipse misses the binomial
    interval, as text: the share, above or below the interval, and the reported against the draws' lateral
    sigma (m)."""
    where = "above" if row.inside_95 > row.interval_hi else "below"
    return (f"{label}: {100 * row.inside_95:.0f} % ({where}; reported lateral σ {row.reported_lateral:.2f} m, "
            f"the draws' {row.lateral:.2f} m)")


def sigma_ratio(a, b, level=0.95, n_boot=2000, seed=0):
    """The ratio of the 1-sigma spreads ``std(a) / std(b)`` of paired draws (d,) and its bootstrap interval.

    The draws are resampled in pairs (draw ``i`` of ``a`` with draw ``i`` of ``b``: the same seed), so the
    interval keeps what the two methods share. Returns ``(ratio, lo, hi)``.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 3:
        raise ValueError(f"sigma_ratio: a {a.shape} and b {b.shape} must be paired draws (d,), d >= 3")
    rng = np.random.default_rng(seed)
    i = rng.integers(0, a.size, size=(int(n_boot), a.size))
    r = np.std(a[i], axis=1, ddof=1) / np.std(b[i], axis=1, ddof=1)
    q = (1 - level) / 2
    return float(np.std(a, ddof=1) / np.std(b, ddof=1)), float(np.quantile(r, q)), float(np.quantile(r, 1 - q))


def axis_errors(draws, method, axis, frame="stations"):
    """TD errors (d,) of one method along ``axis`` (``"lateral"``, ``"highside"``, ``"along"`` or ``"tvd"``, m):
    the borehole axes at the mean direction at TD of method ``frame``, so that two methods' errors of the same
    draws are taken along the same axes."""
    from .attitude import borehole_frame_nev

    e = draws[[f"{method}_err_{c}" for c in "nev"]].to_numpy(float)
    if axis == "tvd":
        return e[:, 2]
    inc = float(np.mean(draws[f"{frame}_inc_td"]))
    azi = float(np.angle(np.mean(np.exp(1j * draws[f"{frame}_azi_td"]))))
    t, h, r = borehole_frame_nev(inc, azi)
    if axis not in ("lateral", "highside", "along"):
        raise ValueError(f"axis: {axis!r} is not one of lateral, highside, along, tvd")
    return e @ {"lateral": r, "highside": h, "along": t}[axis]


def survey_draw(scn, seed, shared=None, filter_name="ekf", smooth=True):
    """One draw of all three surveys of a survey-mode scenario: one INS run with the smoother
    (:func:`mwd.scenarios.run`), its station-only MWD survey on the same draws (:func:`mwd_from_run`).
    ``smooth=False``: the forward survey only, and no INS covariance (the budget runs need the errors alone).

    Returns ``(row, stations)``: :func:`td_row` with ``seed``, and :func:`station_rows`.
    """
    from .scenarios import run

    smooth = smooth and filter_name in ("ukf", "ekf")
    res = run(scn, filter_name, seed=seed, shared=shared, full_cov=smooth, smooth=smooth)
    sr = survey_result(res)
    return {"seed": int(seed), **td_row(sr)}, station_rows(sr, seed)


# --------------------------------------------------------------------------
# the results cache of chapter 7.3
# --------------------------------------------------------------------------

#: the cached configurations: name -> (scenario of data/scenarios, filter, draws, shared groups drawn (None: the
#: scenario's), full run: station rows and the smoother kept); the budget runs (forward only) switch one shared
#: group off at a time, and all of them
RESULT_JOBS = {"case1_survey": ("case1_survey", "ekf", 100, None, True),
               "case3_survey": ("case3_survey", "ekf", 100, None, True),
               "j_well_survey": ("j_well_survey", "ekf", 100, None, True),
               **{f"case1_survey_no_{g.replace(' ', '_')}": ("case1_survey", "ekf", 100,
                                                             tuple(x for x in SHARED_GROUPS if x != g), False)
                  for g in SHARED_GROUPS},
               "case1_survey_sensors": ("case1_survey", "ekf", 100, (), False),
               "j_well_survey_isothermal": ("j_well_survey", "mwd-stations", 100, None, True)}
#: the configurations of :data:`RESULT_JOBS` run with the sensors at their calibration temperature all along
#: (:func:`isothermal`)
ISOTHERMAL_JOBS = ("j_well_survey_isothermal",)


def isothermal(scn):
    """A scenario with the sensors at their calibration temperature all along: the surface temperature set to
    the calibration temperature, no geothermal gradient and no drilling heating (every temperature-dependent
    sensor error of :mod:`mwd.sensors` off, the rest of the draws the same)."""
    from dataclasses import replace

    env = scn.environment
    return replace(scn, environment=replace(env, surface_temperature=env.calibration_temperature, gradient=0.0,
                                            drilling_heating=0.0))


def job_scenario(name):
    """The scenario of a configuration of :data:`RESULT_JOBS` (its shared groups applied)."""
    from dataclasses import replace

    from .scenarios import load_scenario

    scen, _, _, terms, _ = RESULT_JOBS[name]
    scn = load_scenario(scen)
    if terms is not None:
        scn = replace(scn, survey=replace(scn.survey or SurveyConfig(), terms=tuple(terms)))
    return isothermal(scn) if name in ISOTHERMAL_JOBS else scn


def results_files(name, folder=None):
    """The cache files of a configuration: TD rows, station rows, stamp (under ``data/results``)."""
    from pathlib import Path

    from .paths import DATA_DIR

    folder = Path(folder) if folder is not None else DATA_DIR / "results"
    return (folder / f"survey_{name}.td.parquet", folder / f"survey_{name}.stations.parquet",
            folder / f"survey_{name}.json")


def _float32_stations(st):
    """Station rows with their float64 columns as float32 (what the cache keeps)."""
    st = st.copy()
    for c in st.columns:
        if st[c].dtype == np.float64:
            st[c] = st[c].astype(np.float32)
    return st


def _same_bits(a: pd.DataFrame, b: pd.DataFrame):
    """Whether two frames have the same columns in the same order, dtypes and values bit for bit (NaN equal
    to NaN only with the same bits)."""
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        return False
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype != y.dtype:
            return False
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(f"u{x.dtype.itemsize}"), y.view(f"u{y.dtype.itemsize}")):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def parts_from_cache(name, parts, runs, folder=None):
    """Put the draws of the existing cache of ``RESULT_JOBS[name]`` that the folder ``parts`` lacks into it
    (seeds ``1..runs``), so that :func:`write_results` resumes from the cache as from its own parts.

    Only a cache whose stamp is of this package version, scenario hash (:func:`job_scenario`) and filter is
    used; its station rows are the cache's float32 ones (the cache casts the new draws' rows the same way, so
    the merged cache is what one run of all the draws writes). Returns the seeds put in (sorted list).
    """
    import json
    from pathlib import Path

    from . import __version__
    from .montecarlo import scenario_hash

    scen, filt, _, _, keep_stations = RESULT_JOBS[name]
    f_td, f_st, f_js = results_files(name, folder)
    if not f_td.exists() or not f_js.exists() or (keep_stations and not f_st.exists()):
        return []
    stamp = json.loads(f_js.read_text())
    if (stamp.get("version"), stamp.get("filter"), stamp.get("scenario_hash")) != (
            __version__, filt, scenario_hash(job_scenario(name))):
        return []
    parts = Path(parts)
    parts.mkdir(parents=True, exist_ok=True)
    td = pd.read_parquet(f_td)
    st = pd.read_parquet(f_st) if keep_stations else None
    put = []
    for i, seed in enumerate(td.seed.to_numpy()):
        seed = int(seed)
        p = parts / f"draw_{seed:05d}.parquet"
        if seed > runs or p.exists():
            continue
        if keep_stations:
            s = st[st.seed == seed].reset_index(drop=True)
            if s.empty:
                continue
            s.to_parquet(parts / f".st_{seed:05d}.parquet")
            (parts / f".st_{seed:05d}.parquet").rename(parts / f"st_{seed:05d}.parquet")
        td.iloc[[i]].reset_index(drop=True).to_parquet(parts / f".draw_{seed:05d}.parquet")
        (parts / f".draw_{seed:05d}.parquet").rename(p)
        put.append(seed)
    return sorted(put)


def rerun_matches_part(name, seed, parts, scn=None, shared=None):
    """Rerun draw ``seed`` of ``RESULT_JOBS[name]`` and compare it with the one kept in ``parts``: the TD row
    bit for bit, the station rows bit for bit after the cache's float32 cast. Returns ``(same, what)``:
    whether they match and, if not, which table differs."""
    from pathlib import Path

    from .scenarios import error_free

    _, filt, _, _, keep_stations = RESULT_JOBS[name]
    scn = job_scenario(name) if scn is None else scn
    shared = error_free(scn) if shared is None else shared
    row, st = survey_draw(scn, seed, shared, filt, smooth=keep_stations)
    parts = Path(parts)
    if not _same_bits(pd.DataFrame([row]), pd.read_parquet(parts / f"draw_{seed:05d}.parquet")):
        return False, "TD row"
    if keep_stations and not _same_bits(_float32_stations(st),
                                        _float32_stations(pd.read_parquet(parts / f"st_{seed:05d}.parquet"))):
        return False, "station rows"
    return True, ""


def write_results(name, runs=None, parts=None, folder=None, progress=None, from_cache=True, check=True):
    """Run (or resume from ``parts``) the draws of ``RESULT_JOBS[name]`` and write its cache files.

    Each finished draw is kept in ``parts`` (a folder) so that an interrupted job resumes; the cache keeps
    the TD row of every draw and the station rows (float32) with a stamp of the package version, the
    scenario hash and the seeds. ``from_cache``: the draws of the existing cache that ``parts`` lacks are
    taken from it (:func:`parts_from_cache`); ``check``: when draws are taken from the cache and new ones
    are to run, the last draw taken is first rerun and must reproduce its rows bit for bit
    (:func:`rerun_matches_part`), else ``ValueError`` and nothing is written.
    """
    import json
    from pathlib import Path

    from . import __version__
    from .montecarlo import scenario_hash
    from .scenarios import error_free

    scen, filt, n, _, keep_stations = RESULT_JOBS[name]
    n = int(runs or n)
    scn = job_scenario(name)
    parts = Path(parts or f"_build/results_survey/{name}")
    parts.mkdir(parents=True, exist_ok=True)
    taken = parts_from_cache(name, parts, n, folder) if from_cache else []
    todo = [s for s in range(1, n + 1) if not (parts / f"draw_{s:05d}.parquet").exists()]
    shared = None
    if taken and todo and check:
        shared = error_free(scn)
        same, what = rerun_matches_part(name, taken[-1], parts, scn, shared)
        if not same:
            raise ValueError(f"{results_files(name, folder)[0]}: seed {taken[-1]} reruns to another {what}; "
                             "the cached draws are of another code, rerun the job from seed 1")
    for seed in todo:
        p = parts / f"draw_{seed:05d}.parquet"
        shared = error_free(scn) if shared is None else shared
        row, st = survey_draw(scn, seed, shared, filt, smooth=keep_stations)
        st.to_parquet(parts / f".st_{seed:05d}.parquet")
        (parts / f".st_{seed:05d}.parquet").rename(parts / f"st_{seed:05d}.parquet")
        pd.DataFrame([row]).to_parquet(parts / f".draw_{seed:05d}.parquet")
        (parts / f".draw_{seed:05d}.parquet").rename(p)
        if progress is not None:
            progress(seed, n)
    td = pd.concat([pd.read_parquet(parts / f"draw_{s:05d}.parquet") for s in range(1, n + 1)], ignore_index=True)
    f_td, f_st, f_js = results_files(name, folder)
    td.to_parquet(f_td)
    if keep_stations:
        st = pd.concat([pd.read_parquet(parts / f"st_{s:05d}.parquet") for s in range(1, n + 1)],
                       ignore_index=True)
        _float32_stations(st).to_parquet(f_st)
    f_js.write_text(json.dumps({"version": __version__, "scenario": scen, "filter": filt, "runs": n,
                                "scenario_hash": scenario_hash(scn)}, indent=1) + "\n")
    return f_td


def read_results(name, folder=None):
    """The cached TD rows and station rows of a configuration, and its stamp (a dict)."""
    import json

    f_td, f_st, f_js = results_files(name, folder)
    return pd.read_parquet(f_td), pd.read_parquet(f_st) if f_st.exists() else None, json.loads(f_js.read_text())


# --------------------------------------------------------------------------
# what chapter 7.3 shows
# --------------------------------------------------------------------------

def station_sigma_table(stations, method, inc, azi):
    """:func:`mwd.iscwsa.sigma_table` of the draws' spread at each station for one method of the cached
    station rows (:func:`station_rows`); ``inc``, ``azi`` (n,) the true stations' directions (rad)."""
    s = stations[stations.method == method].sort_values(["seed", "station"], kind="stable")
    n = int(s.station.max()) + 1
    e = s[["err_n", "err_e", "err_v"]].to_numpy(float).reshape(-1, n, 3)
    md = s.md_m.to_numpy(float)[:n]
    return iscwsa.sigma_table(md, inc, azi, iscwsa._sample_cov(e))


def budget_table(full, off, sensors=None, method="forward"):
    """The lateral and TVD 1-sigma at TD (m) with every shared group, with each switched off, and with none.

    ``full``: the TD rows of the full run; ``off``: ``group -> TD rows`` of the runs with that group off (seeds
    of the full run, paired draw by draw); ``sensors``: TD rows with no shared group. Each row uses the seeds
    its run shares with the full one (``draws``). Columns: ``lateral``, ``tvd`` (the draws' spread of that
    run), ``lateral_share``, ``tvd_share``, the spread of the paired difference ``full - off`` (m): what the
    group adds, draw by draw, and ``draws``.
    """
    from .attitude import borehole_frame_nev

    def err(rows, seeds):
        r = rows.set_index("seed").loc[seeds]
        return r[[f"{method}_err_{c}" for c in "nev"]].to_numpy(float)

    seeds_full = sorted(set(full.seed))
    r0 = full.set_index("seed").loc[seeds_full]
    inc = float(np.mean(r0[f"{method}_inc_td"]))
    azi = float(np.angle(np.mean(np.exp(1j * r0[f"{method}_azi_td"]))))
    _, _, r = borehole_frame_nev(inc, azi)
    ef = err(full, seeds_full)
    out = {"all shared terms": {"lateral": float(np.std(ef @ r, ddof=1)), "tvd": float(np.std(ef[:, 2], ddof=1)),
                                "lateral_share": np.nan, "tvd_share": np.nan, "draws": len(seeds_full)}}
    runs = [(f"without {g}", rows, True) for g, rows in off.items()]
    if sensors is not None:
        runs.append(("sensors only", sensors, False))
    for label, rows, paired in runs:
        seeds = sorted(set(seeds_full) & set(rows.seed))
        eo, ef = err(rows, seeds), err(full, seeds)
        d = ef - eo
        out[label] = {"lateral": float(np.std(eo @ r, ddof=1)), "tvd": float(np.std(eo[:, 2], ddof=1)),
                      "lateral_share": float(np.std(d @ r, ddof=1)) if paired else np.nan,
                      "tvd_share": float(np.std(d[:, 2], ddof=1)) if paired else np.nan, "draws": len(seeds)}
    return pd.DataFrame.from_dict(out, orient="index")


# --------------------------------------------------------------------------
# the smoother on the outage cases (truth mode)
# --------------------------------------------------------------------------

#: the parts of a run that :func:`rms_parts` splits the mean-square position error into
RUN_PARTS = ("outages", "drilling", "stopped")
#: error columns of :func:`mwd.metrics.navigation_errors` and their names (North, East, height)
_POS = {"lat_m": "north", "lon_m": "east", "height_m": "height"}


def rms_parts(res):
    """What makes a run's position RMS, forward and smoothed: one row of a run made with ``smooth=True``.

    The mean square of each position error (North, East, height, and the 3-D norm ``pos``) over the run,
    split into the epochs inside the aiding's outages (``outages``), the other drilling epochs
    (``drilling``) and the stops (``stopped``): ``<solution>_<axis>_ms_<part>`` (m^2, each the part's
    sum of squares over all epochs of the run, so the parts add up to the run's mean square), with the
    run's RMS ``<solution>_<axis>`` (m) and ``ratio_<axis>`` (smoothed / forward); ``floor_<axis>`` the
    RMS the depth error alone makes along the path (:func:`mwd.smoother.depth_error_floor`), and
    ``share_<part>``, the part's share of the run's epochs.
    """
    from .smoother import depth_error_floor

    if res.smoothed_errors is None:
        raise ValueError(f"rms_parts: the run of {res.scenario.name} seed {res.seed} was made without smooth=True")
    meas = res.measurements
    e = res.errors
    t = e.t_s.to_numpy()
    j = np.clip(np.searchsorted(meas.t, t - 1e-9), 0, meas.t.size - 1)
    drilling = np.asarray(meas.mode)[j] == DRILLING
    out = np.zeros(t.size, bool)
    for a, b in res.scenario.aiding.outages:
        out |= (t >= a) & (t < b)
    masks = {"outages": out, "drilling": drilling & ~out, "stopped": ~drilling & ~out}
    row = {"case": res.scenario.name, "seed": int(res.seed), "epochs": int(t.size)}
    for p, m in masks.items():
        row[f"share_{p}"] = float(np.mean(m))
    floor = depth_error_floor(res)
    for sol, err in (("forward", e), ("smoothed", res.smoothed_errors)):
        x = err[list(_POS)].to_numpy(float)
        sq = {**{n: x[:, i] ** 2 for i, n in enumerate(_POS.values())}, "pos": np.sum(x**2, axis=1)}
        for ax, v in sq.items():
            row[f"{sol}_{ax}"] = float(np.sqrt(np.mean(v)))
            for p, m in masks.items():
                row[f"{sol}_{ax}_ms_{p}"] = float(np.sum(v[m]) / t.size)
    for ax in list(_POS.values()) + ["pos"]:
        row[f"ratio_{ax}"] = row[f"smoothed_{ax}"] / row[f"forward_{ax}"]
    for c, n in _POS.items():
        row[f"floor_{n}"] = float(floor[c])
    row["floor_pos"] = float(np.sqrt(np.sum(floor.to_numpy() ** 2)))
    return row


#: the outage cases of the smoother's halving (truth mode) and their draws
SMOOTHER_CASES = ("case2", "case4")
SMOOTHER_SEEDS = tuple(range(1, 101))
#: the cache of :func:`write_smoother_results` (under ``data/results``)
SMOOTHER_FILE = "survey_smoother_outages.csv"


def write_smoother_results(cases=SMOOTHER_CASES, seeds=SMOOTHER_SEEDS, filter_name="ekf", folder=None,
                           progress=None):
    """Run each outage case with the smoother for every seed and write :func:`rms_parts` of each run to
    :data:`SMOOTHER_FILE`, opened by provenance lines (``# key: value``: tool, package version, filter, seeds)."""
    from pathlib import Path

    from . import __version__
    from .paths import DATA_DIR
    from .scenarios import error_free, load_scenario, run

    rows = []
    for name in cases:
        scn = load_scenario(name)
        shared = error_free(scn)
        for seed in seeds:
            r = run(scn, filter_name, seed=seed, shared=shared, smooth=True)
            rows.append({"scenario": name, **rms_parts(r)})
            del r
            if progress is not None:
                progress(name, seed)
    path = Path(folder) if folder is not None else DATA_DIR / "results"
    path = path / SMOOTHER_FILE
    head = (f"# made by: tools/results_survey.py --smoother\n# package version: {__version__}\n"
            f"# filter: {filter_name}\n# seeds: {min(seeds)}-{max(seeds)}\n")
    tmp = path.with_suffix(".tmp")
    tmp.write_text(head + pd.DataFrame(rows).to_csv(index=False))
    tmp.rename(path)
    return path


def read_smoother_results(folder=None):
    """The table of :func:`write_smoother_results` and its provenance fields (a dict)."""
    from pathlib import Path

    from .files import comment_fields
    from .paths import DATA_DIR

    path = (Path(folder) if folder is not None else DATA_DIR / "results") / SMOOTHER_FILE
    return pd.read_csv(path, comment="#"), comment_fields(path, "tools/results_survey.py --smoother writes it")
