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
trajectory     reference trajectory and error-free IMU of a plan drilled
               by a schedule, written as CSV files
=============  ============================================================

Every command computes its whole answer before printing it. Bad input gives
one line on stderr naming what was wrong (file, row, column) and exit
status 2.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from . import magnetics, paths, survey
from .earth import SurfaceLocation
from .units import DEG

EXIT_BAD_INPUT = 2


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


def _cmd_survey(args):
    tie_on = _floats(args.tie_on, 3, "--tie-on") if args.tie_on is not None else None
    s = survey.read_survey_csv(args.file, units=args.units, tie_on=tie_on)
    tool_length = args.tool_length
    if args.method == "mercury" and tool_length is None:
        tool_length = survey.MERCURY_TOOL_LENGTH[args.units]
    if args.step is not None and (not np.isfinite(args.step) or args.step <= 0):
        raise ValueError(f"--step: {args.step!r} must be a positive length")
    df = s.listing(method=args.method, tool_length=tool_length, step=args.step)
    return df.to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _read_sensor_file(path):
    path = Path(path)
    try:
        df = pd.read_csv(path, skipinitialspace=True)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable CSV file ({str(exc).splitlines()[0]})") from None
    cols = survey._match_columns(df, magnetics.SENSOR_COLUMNS, path)
    out = np.empty((len(df), 6))
    for j, name in enumerate(magnetics.SENSOR_COLUMNS):
        num = pd.to_numeric(df[cols[name]], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(num)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"{path}, row {k + 1}, column {name}: {df[cols[name]].iloc[k]!r} is not a finite number")
        out[:, j] = num
    if len(df) == 0:
        raise ValueError(f"{path}: no rows")
    f_b, B_b = out[:, :3], out[:, 3:]
    for vec, name in ((f_b, "fx/fy/fz"), (B_b, "Bx/By/Bz")):
        zero = np.linalg.norm(vec, axis=1) == 0
        if zero.any():
            k = int(np.argmax(zero))
            raise ValueError(f"{path}, row {k + 1}, columns {name}: the vector is zero, no direction can be found")
    return f_b, B_b


def _cmd_sensor_survey(args):
    f_b, B_b = _read_sensor_file(args.file)
    geo = [args.lat, args.lon, args.date]
    if any(v is not None for v in geo + [args.height_m]) and any(v is None for v in geo):
        raise ValueError("--lat, --lon and --date: give all three (and optionally --height-m) for a true azimuth")
    inc, azi_m, tf = magnetics.survey_from_readings(f_b, B_b)
    df = pd.DataFrame({"Inc": inc / DEG, "AziMag": azi_m / DEG, "Toolface": tf / DEG})
    if args.lat is not None:
        loc = SurfaceLocation.from_degrees(args.lat, args.lon, args.height_m or 0.0)
        field = magnetics.field_at(loc, args.date)
        # in a vertical hole azimuth is undefined and reported 0 (true or magnetic)
        df["AziTrue"] = np.where(inc == 0.0, 0.0, magnetics.true_azimuth(azi_m, field.declination) / DEG)
    return df.to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _cmd_magnetic(args):
    loc = SurfaceLocation.from_degrees(args.lat, args.lon, args.height_m)
    field = magnetics.field_at(loc, args.date)
    buf = io.StringIO()
    pd.DataFrame({"declination_deg": [field.declination / DEG], "dip_deg": [field.dip / DEG],
                  "total_field_nT": [field.total]}).to_csv(buf, index=False, float_format="%.4f",
                                                           lineterminator="\n")
    return buf.getvalue()


def _cmd_plan(args):
    from . import planning

    well = planning.load_plan(paths.resolve(args.file))
    if args.step is not None and (not np.isfinite(args.step) or args.step <= 0):
        raise ValueError(f"--step: {args.step!r} must be a positive length")
    return well.listing(args.step).to_csv(index=False, float_format="%.4f", lineterminator="\n")


def _write_atomically(frames, out_dir):
    """Write ``{name: DataFrame}`` as CSV files into ``out_dir`` without ever leaving a partial file."""
    import os
    import tempfile

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done = []
    try:
        for name, df in frames.items():
            fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=f".{name}.", suffix=".tmp")
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            with os.fdopen(fd, "w", newline="") as fh:
                df.to_csv(fh, index=False, float_format="%.10g", lineterminator="\n")
            done.append((tmp, out_dir / name))
        for tmp, final in done:
            os.replace(tmp, final)
    finally:
        for tmp, _ in done:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [str(final) for _, final in done]


def _cmd_trajectory(args):
    from . import imu, kinematics, planning
    from .units import LENGTH_UNIT

    well = planning.load_plan(paths.resolve(args.file))
    if well.surface is None:
        raise ValueError(f"{args.file}: a trajectory needs the surface location (surface_lat, surface_lon, "
                         "surface_elevation)")
    if args.speed_option is not None:
        speed = kinematics.SPEED_OPTIONS.get(args.speed_option)
        if speed is None:
            raise ValueError(f"--speed-option: {args.speed_option} is not one of {sorted(kinematics.SPEED_OPTIONS)}")
    else:
        speed = args.speed
    kw = {"speed": speed, "stop_duration": args.stop_s, "rate_hz": args.rate,
          "toolface_rate": args.toolface_rate_deg_s * DEG, "initial_stationary": args.initial_s}
    for name, val in kw.items():
        if val is None or not np.isfinite(val):
            raise ValueError(f"--{name}: {val!r} is not a finite number")
    sched = kinematics.DrillingSchedule(**kw)
    ref = kinematics.reference_trajectory(well.survey_m(), sched, well.surface)
    data = imu.ideal_imu(ref)
    imu_df = data.to_frame()
    if args.date is not None:
        b = imu.ideal_magnetometer(ref, args.date)[1:]
        for j, ax in enumerate("xyz"):
            imu_df[f"mag_{ax}_nT"] = b[:, j]
    files = _write_atomically({"reference.csv": ref.to_frame(), "imu.csv": imu_df}, args.out)
    f = LENGTH_UNIT[well.units]
    return (f"wrote {files[0]} and {files[1]}: {len(ref):,} samples at {sched.rate_hz:g} Hz over "
            f"{ref.t[-1] / 3600:.2f} h, MD {ref.md[0]:.2f}-{ref.md[-1]:.2f} m ({well.td * f:.2f} m planned), "
            f"{len(ref.stations)} survey stations\n")


def _cmd_simulate(args):
    from . import metrics, plots, scenarios

    scn = scenarios.load_scenario(args.file)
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
        res = scenarios.run(scn, args.filter, seed=args.seed, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    table = res.rms.to_frame(name=f"{scn.name} ({args.filter.upper()})").T
    text = table.to_string(float_format=lambda v: f"{v:.3f}") + "\n"
    if args.out is not None:
        out = Path(args.out)
        est = res.estimates
        frame = res.errors.copy()
        C = est.pos
        frame.insert(1, "lat_deg", C[:, 0] / DEG)
        frame.insert(2, "lon_deg", C[:, 1] / DEG)
        frame.insert(3, "h_m", C[:, 2])
        for j, name in enumerate(("ve_est_mps", "vn_est_mps", "vu_est_mps")):
            frame[name] = est.v[:, j]
        from .filters import STATE_NAMES

        for j, name in enumerate(STATE_NAMES):
            frame[f"sigma_{name}"] = est.sigma[:, j]
        files = _write_atomically({"rms.csv": table.reset_index(drop=True)[list(metrics.RMS_COLUMNS)],
                                   "estimates.csv": frame}, out)
        figs = plots.save_result_figures(res, out)
        text += f"wrote {', '.join(files + figs)}\n"
    return text


def build_parser():
    p = _Parser(prog="python -m mwd", description="Inertial MWD surveying tools (the mwd package).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("survey", help="positions of a survey listing (CSV with MD, Inc, Azi in degrees)")
    s.add_argument("file", help="CSV listing with columns MD, Inc, Azi (degrees)")
    s.add_argument("--method", choices=survey.METHODS, default="mcm", help="survey calculation method (default mcm)")
    s.add_argument("--units", choices=("m", "ft"), default="m", help="length unit of MD (default m)")
    s.add_argument("--step", type=float, help="resample every STEP along the minimum-curvature arcs")
    s.add_argument("--tie-on", metavar="TVD,NORTH,EAST",
                   help="position of the first station (default TVD = its MD, North = East = 0)")
    s.add_argument("--tool-length", type=float,
                   help="survey-tool length for --method mercury (default 15 ft / 4.572 m)")
    s.set_defaults(run=_cmd_survey)

    ss = sub.add_parser("sensor-survey", help="inclination, magnetic azimuth, toolface from fx..Bz readings")
    ss.add_argument("file", help="CSV with fx, fy, fz (m/s^2, +g up) and Bx, By, Bz (nT) in body axes")
    ss.add_argument("--lat", type=float, help="latitude (deg) for the declination")
    ss.add_argument("--lon", type=float, help="longitude (deg)")
    ss.add_argument("--height-m", type=float, help="ellipsoidal height (m, default 0)")
    ss.add_argument("--date", help="date YYYY-MM-DD")
    ss.set_defaults(run=_cmd_sensor_survey)

    m = sub.add_parser("magnetic", help="declination, dip and total field from IGRF-14")
    m.add_argument("--lat", type=float, required=True, help="geodetic latitude (deg)")
    m.add_argument("--lon", type=float, required=True, help="longitude (deg, east positive)")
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
    si.add_argument("--filter", choices=("ukf", "ekf"), default="ukf", help="navigation filter (default ukf)")
    si.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    si.add_argument("--out", help="folder for rms.csv, estimates.csv and the figures")
    si.set_defaults(run=_cmd_simulate)
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        text = args.run(args)
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        sys.stderr.write(f"python -m mwd {args.command}: error: {msg}\n")
        return EXIT_BAD_INPUT
    sys.stdout.write(text)
    return 0
