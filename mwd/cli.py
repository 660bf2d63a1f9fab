"""Command line: ``python -m mwd <command> ...``.

Commands
--------
=============  ============================================================
survey         positions of a survey listing by one of six methods
sensor-survey  inclination, azimuth and toolface from accelerometer and
               magnetometer readings (thesis eqs. 1.1-1.3)
magnetic       declination, dip and total field from IGRF-14
plan           the survey listing of a YAML well plan (Types 1-3, segments)
simulate       run a scenario (thesis Cases 1-5) with the UKF or the EKF
montecarlo     many draws of a scenario on a Dask cluster: RMS spread and
               the filter's consistency (NEES, NIS)
trajectory     reference trajectory and error-free IMU of a plan drilled
               by a schedule, written as CSV files
=============  ============================================================

Every command computes its whole answer before printing it. Bad input gives
one line on stderr naming what was wrong (file, row, column) and exit
status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import pickle
import signal
import sys
import traceback
from pathlib import Path

from .choices import FILTERS, STATIONS_ONLY, SURVEY_METHODS

#: the modules and names the commands use, imported by :func:`_import_numerics` once a command is to run
#: (``--help`` and a usage error need none of them); the second group only for the commands that simulate
_NUMERICS = ("np", "pd", "files", "magnetics", "paths", "plan_file", "survey", "SurfaceLocation", "DEG", "LENGTH_UNIT")
_SIMULATION = ("imu", "kinematics", "metrics", "plots", "scenarios", "survey_table", "STATE_NAMES")
#: the commands that need :data:`_SIMULATION` (SciPy, the filters and the scenarios come with them)
_SIMULATING = ("simulate", "montecarlo", "trajectory")


def _import_numerics(simulation=True):
    """Import numpy, pandas and the package's modules the commands use into this module (once).

    ``simulation``: also those of :data:`_SIMULATION` (the surveying commands need none of them).
    """
    global np, pd, files, magnetics, paths, plan_file, survey, SurfaceLocation, DEG, LENGTH_UNIT
    global imu, kinematics, metrics, plots, scenarios, survey_table, STATE_NAMES
    if "survey" not in globals():
        import numpy as np
        import pandas as pd

        from . import files, magnetics, paths, plan_file, survey
        from .earth import SurfaceLocation
        from .units import DEG, LENGTH_UNIT
    if simulation and "survey_table" not in globals():
        from . import imu, kinematics, metrics, plots, scenarios, survey_table
        from .filters import STATE_NAMES


def __getattr__(name):
    if name in _NUMERICS + _SIMULATION:
        _import_numerics()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

EXIT_BAD_INPUT = 2
#: exit status after Ctrl-C (128 + SIGINT), as shells report it
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line and exits with status 2."""

    def error(self, message):  # pragma: no cover - exercised through the CLI tests
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _floats(text, n, name):
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != n or not all(np.isfinite(vals)):
        raise ValueError(f"{name}: {text!r} must be {n} comma-separated numbers")
    return vals


def _location(lat, lon, height_m):
    """The surface location of the ``--lat``, ``--lon`` (-180 to 360) and ``--height-m`` options."""
    try:
        return SurfaceLocation.from_degrees(lat, lon, height_m)
    except ValueError as exc:
        msg = str(exc)
        for internal, option in (("lat_deg:", "--lat:"), ("lon_deg:", "--lon:"), ("h_m:", "--height-m:")):
            msg = msg.replace(internal, option)
        raise ValueError(msg) from None


def _check_finite(frame, path, same_rows=True):
    """ValueError naming the first non-finite cell of a computed ``frame``.

    With ``same_rows`` the frame's rows are the file's data rows (counted from
    1); otherwise they are rows of a resampled listing.
    """
    bad = files.first_non_finite(frame)
    if bad is not None:
        row, col = bad
        where = f"{path}, row {row}: the computed {col}" if same_rows else f"{path}: {col} in listing row {row}"
        raise ValueError(f"{where} is not a finite number (it overflows); the numbers in the file are too large")


def _cmd_survey(args):
    tie_on = _floats(args.tie_on, 3, "--tie-on") if args.tie_on is not None else None
    s = survey.read_survey_csv(args.file, units=args.units, tie_on=tie_on, solution=args.solution)
    tool_length = args.tool_length
    if args.method == "mercury" and tool_length is None:
        tool_length = survey.MERCURY_TOOL_LENGTH[args.units]
    if args.step is not None:
        survey.check_listing_step(s.md[0], s.md[-1], args.step, "--step")
    with np.errstate(over="ignore", invalid="ignore"):
        df = s.listing(method=args.method, tool_length=tool_length, step=args.step)
    _check_finite(df, args.file, same_rows=args.step is None)
    return df.to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _read_sensor_file(path):
    """Accelerometer (m/s^2) and magnetometer (nT) readings ``(n, 3)`` each, from a CSV file."""
    cols = files.read_csv_columns(path, magnetics.SENSOR_COLUMNS)
    out = np.column_stack([cols[name] for name in magnetics.SENSOR_COLUMNS])
    for j, name in enumerate(magnetics.SENSOR_COLUMNS):
        bad = ~np.isfinite(out[:, j])
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"{path}, row {k + 1}, column {name}: {out[k, j]!r} is not a finite number")
    if len(out) == 0:
        raise ValueError(f"{path}: no rows")
    f_b, B_b = out[:, :3], out[:, 3:]
    for vec, name in ((f_b, "fx/fy/fz"), (B_b, "Bx/By/Bz")):
        zero = ~np.any(vec != 0.0, axis=1)
        if zero.any():
            k = int(np.argmax(zero))
            raise ValueError(f"{path}, row {k + 1}, columns {name}: the vector is zero, no direction can be found")
    return f_b, B_b


def _cmd_sensor_survey(args):
    f_b, B_b = _read_sensor_file(args.file)
    geo = [args.lat, args.lon, args.date]
    if any(v is not None for v in geo + [args.height_m]) and any(v is None for v in geo):
        raise ValueError("--lat, --lon and --date: give all three (and optionally --height-m) for a true azimuth")
    with np.errstate(over="ignore", invalid="ignore"):
        inc, azi_m, tf = magnetics.survey_from_readings(f_b, B_b)
    df = pd.DataFrame({"Inc": inc / DEG, "AziMag": azi_m / DEG, "Toolface": tf / DEG})
    _check_finite(df, args.file)
    if args.lat is not None:
        loc = _location(args.lat, args.lon, args.height_m or 0.0)
        field = magnetics.field_at(loc, args.date)
        # in a vertical hole azimuth is undefined and reported 0 (true or magnetic)
        df["AziTrue"] = np.where(inc == 0.0, 0.0, magnetics.true_azimuth(azi_m, field.declination) / DEG)
    return df.to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _cmd_magnetic(args):
    loc = _location(args.lat, args.lon, args.height_m)
    field = magnetics.field_at(loc, args.date)
    buf = io.StringIO()
    pd.DataFrame({"declination_deg": [field.declination / DEG], "dip_deg": [field.dip / DEG],
                  "total_field_nT": [field.total]}).to_csv(buf, index=False, float_format="%.4f",
                                                           lineterminator="\n")
    return buf.getvalue()


def _cmd_plan(args):
    well = plan_file.load_plan(paths.resolve(args.file))
    if args.step is not None:
        survey.check_listing_step(0.0, well.td, args.step, "--step")
    return well.listing(args.step).to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _schedule_from_options(args, md_start, md_end):
    """The trajectory command's :class:`~mwd.kinematics.DrillingSchedule`; errors name the options."""
    if args.speed_option is not None:
        speed = kinematics.SPEED_OPTIONS.get(args.speed_option)
        if speed is None:
            raise ValueError(f"--speed-option: {args.speed_option} is not one of {sorted(kinematics.SPEED_OPTIONS)}")
        speed_opt = ("--speed-option", args.speed_option, "")
    else:
        speed = args.speed
        speed_opt = ("--speed", args.speed, " m/s")
    # schedule field: (option, value as given, unit as the option takes it)
    options = {"speed": speed_opt, "stop_duration": ("--stop-s", args.stop_s, " s"),
               "rate_hz": ("--rate", args.rate, " Hz"),
               "toolface_rate": ("--toolface-rate-deg-s", args.toolface_rate_deg_s, " deg/s"),
               "initial_stationary": ("--initial-s", args.initial_s, " s")}
    try:
        sched = kinematics.DrillingSchedule(speed=speed, stop_duration=args.stop_s, rate_hz=args.rate,
                                            toolface_rate=args.toolface_rate_deg_s * DEG,
                                            initial_stationary=args.initial_s)
        kinematics.sample_count(kinematics.motion_profile(md_start, md_end, sched), sched)
    except kinematics.ScheduleError as exc:
        named = [options[f] for f in exc.fields if f in options]
        if not named:
            raise
        given = " and ".join(f"{opt} {val:g}{unit}" for opt, val, unit in named)
        # the rule of a single field ends in the field's internal unit, e.g. "(rad/s)": the option shows its own
        rule = exc.rule.split(" (")[0] if len(exc.fields) == 1 else exc.rule
        raise ValueError(f"{given}: {rule}") from None
    return sched


def _cmd_trajectory(args):
    well = plan_file.load_plan(paths.resolve(args.file))
    if well.surface is None:
        raise ValueError(f"{args.file}: a trajectory needs the surface location (surface_lat, surface_lon, "
                         "surface_elevation)")
    survey_m = well.survey_m()
    sched = _schedule_from_options(args, survey_m.md[0], survey_m.md[-1])
    with files.OutputFolder(args.out, "--out") as out:
        _note_compiling(args)  # after every check of the input and the output folder
        ref = kinematics.reference_trajectory(survey_m, sched, well.surface)
        imu_df = imu.ideal_imu(ref).to_frame()
        if args.date is not None:
            b = imu.ideal_magnetometer(ref, args.date)[1:]
            for j, ax in enumerate("xyz"):
                imu_df[f"mag_{ax}_nT"] = b[:, j]
        out.write_csv("reference.csv", ref.to_frame())
        out.write_csv("imu.csv", imu_df)
        written = out.commit()
    f = LENGTH_UNIT[well.units]
    return (f"wrote {written[0]} and {written[1]}: {len(ref):,} samples at {sched.rate_hz:g} Hz over "
            f"{ref.t[-1] / 3600:.2f} h, MD {ref.md[0]:.2f}-{ref.md[-1]:.2f} m ({well.td * f:.2f} m planned), "
            f"{len(ref.stations)} survey stations\n")


def _note_compiling(args):
    """One line on stderr when the compiled kernels are not cached yet (the first run after installation)."""
    from ._kernels import cache_is_cold

    if cache_is_cold(getattr(args, "filter", args.command)):
        sys.stderr.write(f"python -m mwd {args.command}: compiling the numerical kernels once (numba, about a "
                         "minute); later runs load them from the cache\n")
        sys.stderr.flush()


def _run_scenario(scn, args):
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=1, desc=f"{scn.name} {args.filter.upper()}", unit="epoch", leave=False)

        def progress(i, n):
            if bar.total != n:
                bar.total = n
            if i % 200 == 0 or i == n:
                bar.n = i
                bar.refresh()
    else:
        progress = None
    try:
        # survey.csv's definitive survey: the forward moments kept, smoothed while the figures are drawn
        smooth = "later" if args.out is not None and args.filter in ("ukf", "ekf") else False
        return scenarios.run(scn, args.filter, seed=args.seed, progress=progress, smooth=smooth)
    finally:
        if bar is not None:
            bar.close()


class _Child:
    """``fn(data)`` run in a forked child process while this one goes on, ``data`` sent later (:meth:`send`).

    The child is forked at once: it calls ``prepare()`` (imports, say) while
    this process computes ``data``, then waits for it. :meth:`send` pickles
    ``data`` to the child (keep it small); :meth:`result` waits for the value
    ``fn`` returned there, or raises the exception it raised (an ``OSError``
    again as an ``OSError``, Ctrl-C as ``KeyboardInterrupt``, anything else as a
    ``RuntimeError`` carrying the child's traceback). The child ends with
    ``os._exit``: no cleanup of this process (no ``with`` block, no atexit
    handler) runs twice. Leaving the ``with`` block before :meth:`result`
    (an error, Ctrl-C) kills the child and waits for it, so that it writes
    nothing afterwards. Where the platform has no ``fork``, :meth:`send`
    calls ``prepare`` and ``fn`` in this process.
    """

    def __init__(self, fn, prepare=None):
        self.fn, self.prepare = fn, prepare
        self.pid = None
        self._answer = None
        if not hasattr(os, "fork"):  # pragma: no cover - POSIX systems fork
            return
        sys.stderr.flush()
        data_r, data_w = os.pipe()
        answer_r, answer_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(data_w)
            os.close(answer_r)
            self._serve(data_r, answer_w)
        os.close(data_r)
        os.close(answer_w)
        self.pid, self._data, self._answer_pipe = pid, data_w, answer_r

    def _serve(self, data_r, answer_w):
        code = 1
        try:
            try:
                if self.prepare is not None:
                    self.prepare()
                with os.fdopen(data_r, "rb") as fh:
                    payload = fh.read()
                if not payload:  # the parent gave up before sending anything
                    os._exit(0)
                answer, code = ("ok", self.fn(pickle.loads(payload))), 0
            except OSError as exc:
                answer = ("oserror", (exc.errno, exc.strerror, str(exc)))
            except KeyboardInterrupt:
                answer, code = ("interrupted", None), EXIT_INTERRUPTED
            except BaseException:
                answer = ("error", traceback.format_exc())
            with os.fdopen(answer_w, "wb") as fh:
                pickle.dump(answer, fh)
        finally:
            os._exit(code)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.pid is not None:  # left without result(): end the child first
            with contextlib.suppress(OSError):
                os.kill(self.pid, signal.SIGKILL)
            self._reap()
        return False

    def _close(self, fd):
        with contextlib.suppress(OSError, TypeError):
            os.close(fd)

    def _reap(self):
        pid, self.pid = self.pid, None
        self._close(self._data)
        self._close(self._answer_pipe)
        try:
            return os.waitpid(pid, 0)[1]
        except ChildProcessError:  # pragma: no cover - reaped elsewhere
            return 0

    def send(self, data):
        """Hand ``data`` to the child (it then calls ``fn(data)``)."""
        if self.pid is None:  # pragma: no cover - no fork: here and now
            try:
                if self.prepare is not None:
                    self.prepare()
                self._answer = (True, self.fn(data))
            except Exception as exc:
                self._answer = (False, exc)
            return
        try:
            with os.fdopen(os.dup(self._data), "wb") as fh:
                pickle.dump(data, fh, protocol=pickle.HIGHEST_PROTOCOL)
        except BrokenPipeError:  # the child ended early: result() tells why
            pass
        finally:
            self._close(self._data)
            self._data = None

    def result(self):
        """What ``fn`` returned in the child, or its exception raised here."""
        if self.pid is not None:
            with os.fdopen(os.dup(self._answer_pipe), "rb") as fh:
                payload = fh.read()
            status = self._reap()
            try:
                kind, value = pickle.loads(payload)
            except Exception:
                kind, value = "error", f"the child process ended with status {status} and no answer\n"
            if kind == "ok":
                self._answer = (True, value)
            elif kind == "oserror":
                self._answer = (False, OSError(*value[:2]) if value[1] else OSError(value[2]))
            elif kind == "interrupted":
                self._answer = (False, KeyboardInterrupt())
            else:
                self._answer = (False, RuntimeError(f"in the child process that writes the figures:\n{value}"))
        ok, value = self._answer
        if not ok:
            raise value
        return value


def _import_matplotlib():
    """matplotlib with the Agg backend, imported (the figures' child process does it while the run computes)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot  # noqa: F401


def _estimates_frame(res):
    """The errors of a run with the estimated position, velocity and the filter's sigmas, for ``estimates.csv``."""
    _import_numerics()
    est = res.estimates
    frame = res.errors.copy()
    frame.insert(1, "lat_deg", est.pos[:, 0] / DEG)
    frame.insert(2, "lon_deg", est.pos[:, 1] / DEG)
    frame.insert(3, "h_m", est.pos[:, 2])
    for j, name in enumerate(("ve_est_mps", "vn_est_mps", "vu_est_mps")):
        frame[name] = est.v[:, j]
    for j, name in enumerate(STATE_NAMES):
        frame[f"sigma_{name}"] = est.sigma[:, j]
    return frame


def _cmd_simulate(args):
    if Path(args.file).is_dir():
        files.check_input_file(args.file, "scenario file")
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed: {args.seed} must be a non-negative integer")
    if args.survey_step is not None and not (args.survey_step > 0 and np.isfinite(args.survey_step)):
        raise ValueError(f"--survey-step: {args.survey_step:g} must be a positive number of metres")
    scn = scenarios.load_scenario(args.file)
    if args.filter == "mwd-stations":
        return _simulate_stations(scn, args)
    folder = contextlib.nullcontext() if args.out is None else files.OutputFolder(args.out, "--out")
    with folder as out, contextlib.ExitStack() as stack:
        _note_compiling(args)  # after every check of the input and the output folder
        if out is not None:
            # the figures in a child process: it imports matplotlib while this one runs the scenario, then draws
            # the forward run while this one writes the CSV files and smooths (on two cores the command's tail
            # takes the longer of the two, not their sum)
            staging = out.staging
            figures = stack.enter_context(_Child(lambda data: plots.save_result_figures(data, staging),
                                                 prepare=_import_matplotlib))
        res = _run_scenario(scn, args)
        if out is not None:
            figures.send(plots.result_figure_data(res))  # the forward run is all the figures show
        table = res.rms.to_frame(name=f"{scn.name} ({args.filter.upper()})").T
        text = table.to_string(float_format=lambda v: f"{v:.3f}") + "\n"
        if res.shock_log is not None:
            text += res.shock_log.text() + "\n"
        if scn.magnetics is not None and (scn.magnetics.corrections or scn.magnetics.interference is not None):
            from . import interference

            summary = interference.run_summary(res)
            text += ("magnetic corrections at the stations (INS headings: this run's filter):\n"
                     + summary.to_string(float_format=lambda v: f"{v:.3f}") + "\n")
        if out is not None:
            out.write_csv("rms.csv", table.reset_index(drop=True)[list(metrics.RMS_COLUMNS)])
            out.write_csv("estimates.csv", _estimates_frame(res))
            if res.smoothed is None and res.estimates.moments is not None:  # run with smooth="later"
                scenarios.smooth_result(res)
            if res.measurements.survey is not None:  # survey mode: the stations' chains, each method's ellipse
                from . import survey_mode

                out.write_csv("survey.csv", survey_mode.survey_result(res).frame())
            else:
                out.write_csv("survey.csv", survey_table.run_survey(res, args.survey_step))
            try:
                names = figures.result()
            except OSError as exc:
                raise ValueError(f"--out: {args.out}: cannot write the figures ({exc.strerror or exc})") from None
            for p in names:
                out.add(Path(p).name)
            text += f"wrote {', '.join(out.commit())}\n"
    return text


def _simulate_stations(scn, args):
    """``simulate --filter mwd-stations``: the station-only MWD survey, its 1-sigma at TD and survey.csv."""
    from . import iscwsa

    frame, draws = iscwsa.scenario_stations(scn, args.seed)
    td = frame.iloc[-1]
    text = (f"{scn.name} (MWD stations, {draws.pos.shape[0]} draws): {len(frame)} stations, 1-sigma at TD "
            f"high side {td.sigma_highside_m:.2f} m, lateral {td.sigma_lateral_m:.2f} m, along hole "
            f"{td.sigma_along_m:.2f} m, TVD {td.sigma_tvd_m:.2f} m\n")
    if args.out is not None:
        with files.OutputFolder(args.out, "--out") as out:
            out.write_csv("survey.csv", frame)
            text += f"wrote {', '.join(out.commit())}\n"
    return text


def _cmd_montecarlo(args):
    from . import montecarlo

    if Path(args.file).is_dir():
        files.check_input_file(args.file, "scenario file")
    if args.runs < 1:
        raise ValueError(f"--runs: {args.runs} must be at least 1")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed: {args.first_seed} must be a non-negative integer")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: {args.workers} must be at least 1")
    scn = scenarios.load_scenario(args.file)
    args.interrupted = f"interrupted; the completed draws are kept in {args.out} (--resume continues)"
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=args.runs, desc=f"{scn.name} {args.filter.upper()}", unit="draw", leave=False)

        def progress(i, n):
            bar.n = i
            bar.refresh()
    else:
        progress = None
    try:
        draws, epochs = montecarlo.run_job(scn, args.filter, args.runs, args.out, first_seed=args.first_seed,
                                           workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                                           progress=progress, timeout_s=args.timeout,
                                           on_start=lambda: _note_compiling(args))
    except ValueError as exc:
        msg = str(exc)
        for internal, option in (("scheduler:", "--scheduler:"), ("runs:", "--runs:"),
                                 ("first_seed:", "--first-seed:")):
            if msg.startswith(internal):
                msg = option + msg[len(internal):]
        raise ValueError(msg) from None
    finally:
        if bar is not None:
            bar.close()
    return montecarlo.summary_text(draws, epochs, scn, args.filter) + f"results in {args.out}\n"


def _seed_number(text):
    """A whole number for ``--first-seed`` (argparse reports anything else)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def build_parser():
    p = _Parser(prog="python -m mwd", description="Inertial MWD surveying tools (the mwd package).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("survey", help="positions of a survey listing (CSV with MD, Inc, Azi in degrees)")
    s.add_argument("file", help="CSV listing with columns MD, Inc, Azi (degrees)")
    s.add_argument("--method", choices=SURVEY_METHODS, default="mcm", help="survey calculation method (default mcm)")
    s.add_argument("--units", choices=("m", "ft"), default="m", help="length unit of MD (default m)")
    s.add_argument("--step", type=float, help="resample every STEP along the minimum-curvature arcs")
    s.add_argument("--tie-on", metavar="TVD,NORTH,EAST",
                   help="position of the first station (default TVD = its MD, North = East = 0)")
    s.add_argument("--solution", help="the rows of one solution of a file with a solution column "
                   "(survey.csv of simulate: forward, smoothed)")
    s.add_argument("--tool-length", type=float,
                   help="survey-tool length for --method mercury (default 15 ft / 4.572 m)")
    s.set_defaults(run=_cmd_survey)

    ss = sub.add_parser("sensor-survey", help="inclination, magnetic azimuth, toolface from fx..Bz readings")
    ss.add_argument("file", help="CSV with fx, fy, fz (m/s^2, +g up) and Bx, By, Bz (nT) in body axes")
    ss.add_argument("--lat", type=float, help="latitude (deg) for the declination")
    ss.add_argument("--lon", type=float, help="longitude (deg, east positive; -180 to 180 or 0 to 360)")
    ss.add_argument("--height-m", type=float, help="ellipsoidal height (m, default 0)")
    ss.add_argument("--date", help="date YYYY-MM-DD")
    ss.set_defaults(run=_cmd_sensor_survey)

    m = sub.add_parser("magnetic", help="declination, dip and total field from IGRF-14")
    m.add_argument("--lat", type=float, required=True, help="geodetic latitude (deg)")
    m.add_argument("--lon", type=float, required=True, help="longitude (deg, east positive; -180 to 180 or 0 to 360)")
    m.add_argument("--height-m", type=float, default=0.0, help="ellipsoidal height (m)")
    m.add_argument("--date", required=True, help="date YYYY-MM-DD (1900-01-01 to 2030-01-01)")
    m.set_defaults(run=_cmd_magnetic)

    pl = sub.add_parser("plan", help="survey listing of a YAML well plan")
    pl.add_argument("file", help="YAML plan (see data/*.yaml)")
    pl.add_argument("--step", type=float, help="listing interval (default 30 m or 100 ft)")
    pl.set_defaults(run=_cmd_plan)

    tr = sub.add_parser("trajectory", help="reference trajectory and error-free IMU of a plan, as CSV")
    tr.add_argument("file", help="YAML plan with a surface location")
    sp = tr.add_mutually_exclusive_group()
    sp.add_argument("--speed", type=float, default=0.1, help="drilling speed, m/s (default 0.1)")
    sp.add_argument("--speed-option", type=int, help="the thesis' speed option 1, 2 or 3")
    tr.add_argument("--stop-s", type=float, default=300.0, help="stop at each stand connection, s (default 300)")
    tr.add_argument("--rate", type=float, default=100.0, help="IMU rate, Hz (default 100)")
    tr.add_argument("--toolface-rate-deg-s", type=float, default=10.0,
                    help="string rotation while drilling, deg/s (default 10)")
    tr.add_argument("--initial-s", type=float, default=600.0, help="initial stationary period, s (default 600)")
    tr.add_argument("--date", help="YYYY-MM-DD: add ideal magnetometer columns (IGRF-14)")
    tr.add_argument("--out", required=True, help="output folder for reference.csv and imu.csv")
    tr.set_defaults(run=_cmd_trajectory)

    si = sub.add_parser("simulate", help="run a scenario (data/scenarios/case1.yaml ...) with the UKF or EKF")
    si.add_argument("file", help="scenario YAML (or a name such as case1)")
    si.add_argument("--filter", choices=FILTERS + (STATIONS_ONLY,), default="ukf",
                    help="navigation filter: the full UKF, the EKF or the reduced-cost UKF (default ukf); "
                         "mwd-stations: the station-only MWD survey")
    si.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    si.add_argument("--out", help="folder for rms.csv, estimates.csv, survey.csv and the figures")
    si.add_argument("--survey-step", type=float,
                    help="survey.csv: a row every SURVEY_STEP m of MD besides the stations")
    si.set_defaults(run=_cmd_simulate)

    mc = sub.add_parser("montecarlo", help="many draws of a scenario (Dask): RMS spread, NEES and NIS")
    mc.add_argument("file", help="scenario YAML (or a name such as case1)")
    mc.add_argument("--runs", type=int, required=True, help="number of draws N")
    mc.add_argument("--filter", choices=FILTERS + (STATIONS_ONLY,), default="ukf",
                    help="navigation filter: the full UKF, the EKF or the reduced-cost UKF (default ukf); "
                         "mwd-stations: the station-only MWD survey on the same draws")
    mc.add_argument("--first-seed", type=_seed_number, default=1, help="seed of the first draw (default 1)")
    mc.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    mc.add_argument("--scheduler", help="address of an existing Dask scheduler (tcp://host:8786)")
    mc.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for --scheduler (default 10)")
    mc.add_argument("--out", required=True, help="output folder (Parquet tables and manifest)")
    mc.add_argument("--resume", action="store_true", help="continue a job in --out, skipping its completed draws")
    mc.set_defaults(run=_cmd_montecarlo)
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    _import_numerics(args.command in _SIMULATING)
    try:
        text = args.run(args)
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        sys.stderr.write(f"python -m mwd {args.command}: error: {msg}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        what = getattr(args, "interrupted", "interrupted; no output was written or changed")
        sys.stderr.write(f"python -m mwd {args.command}: {what}\n")
        return EXIT_INTERRUPTED
    sys.stdout.write(text)
    return 0
