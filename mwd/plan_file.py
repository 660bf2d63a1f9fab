"""Plan files: the YAML schema of a well plan and its reader (the degree edge of :mod:`mwd.planning`).

A plan file is a mapping of the keys below (lengths in the plan's
``units``, angles in degrees, rates in deg/30 m or deg/100 ft); see
``data/example_*.yaml`` and ``data/thesis_table_5_4.yaml``. It is read with
:mod:`mwd.config`, so a problem is reported as ``"<file>: <key path>: ..."``
(segments counted from 1: ``segments[2].arc.dls``). This module only
reads: every rule on the geometry (what a design can reach, which arc
keys go together, inclination limits, a well that climbs above the
wellhead) is checked once, by the design functions of :mod:`mwd.planning`,
whose messages are prefixed with the file.
"""

from __future__ import annotations

from pathlib import Path

from .config import Node, read_yaml
from .earth import SurfaceLocation, local_from_geodetic, normalize_longitude_deg
from .planning import (Arc, Hold, PlannedWell, design_build_hold, design_build_hold_drop,
                       design_build_hold_drop_to_inclination, design_deep_build, design_segments, radius_from_dls)
from .units import DEG, LENGTH_UNIT, check_length_units

#: design types, as plan files spell them
PLAN_TYPES = ("build-hold", "build-hold-drop", "deep-build", "segments")
#: keys every plan file may carry
COMMON_KEYS = ("name", "units", "type", "max_inclination", "surface_lat", "surface_lon", "surface_elevation")
_TARGET_KEYS = ("kop_tvd", "kop_md", "target_tvd", "target_north", "target_east", "target_lat", "target_lon")
#: keys each design type may carry besides :data:`COMMON_KEYS`
TYPE_KEYS = {
    "build-hold": _TARGET_KEYS + ("build_rate",),
    "build-hold-drop": _TARGET_KEYS + ("build_rate", "drop_rate", "final_inclination", "drop_end_tvd",
                                        "hold_inclination", "drop_start_tvd", "azimuth"),
    "deep-build": _TARGET_KEYS + ("build_rate",),
    "segments": ("segments",),
}
#: every key a plan file may carry
PLAN_KEYS = tuple(dict.fromkeys(COMMON_KEYS + sum(TYPE_KEYS.values(), ())))
#: keys of an ``arc`` segment
ARC_KEYS = ("dls", "toolface", "azimuth", "to_inclination", "length", "to_azimuth")


def _parse_segments(root: Node, units):
    """The :class:`~mwd.planning.Hold` and :class:`~mwd.planning.Arc` list of ``segments`` (radians, radii)."""
    node = root["segments"]
    if node.missing:
        node.fail("missing (required for type segments)")
    items = node.items("a non-empty list of segments")
    if not items:
        node.fail(f"expected a non-empty list of segments, got {node.value!r}")
    out = []
    for item in items:
        v = item.value
        if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in ("hold", "arc"):
            item.fail(f"expected a mapping with one key, hold or arc, got {v!r}")
        if "hold" in v:
            out.append(Hold(item["hold"].number()))
            continue
        arc = item["arc"].mapping(ARC_KEYS, what=f"a mapping of {', '.join(ARC_KEYS)}")
        radius = radius_from_dls(arc["dls"].number(positive=True), units)
        deg = {k: arc[k].number(None) for k in ("toolface", "azimuth", "to_inclination", "to_azimuth")}
        out.append(Arc(radius, **{k: (None if x is None else x * DEG) for k, x in deg.items()},
                       length=arc["length"].number(None)))
    return out


def plan_from_dict(d, source="plan") -> PlannedWell:
    """Build a :class:`~mwd.planning.PlannedWell` from a plan mapping (the parsed YAML of a plan file).

    Keys (lengths in ``units``, angles in degrees, rates in deg/30 m or
    deg/100 ft): ``name``, ``units`` (``m`` | ``ft``, required), ``type``
    (:data:`PLAN_TYPES`, required), ``kop_tvd`` | ``kop_md``, ``build_rate``,
    ``drop_rate``, ``final_inclination``, ``hold_inclination``,
    ``drop_start_tvd``, ``drop_end_tvd``, ``azimuth``, ``max_inclination``
    (default 90), ``target_tvd``, ``target_north`` and ``target_east``
    (relative to the wellhead) or ``target_lat`` and ``target_lon``,
    ``surface_lat``, ``surface_lon``, ``surface_elevation`` (ellipsoidal
    height of the wellhead, plan units), ``segments``.

    A ``build-hold-drop`` with ``hold_inclination`` and ``drop_start_tvd``
    is designed to that inclination along ``azimuth``
    (:func:`~mwd.planning.design_build_hold_drop_to_inclination`); with a
    target it is target-driven (:func:`~mwd.planning.design_build_hold_drop`).
    A target given by latitude and longitude is converted with
    :func:`mwd.earth.local_from_geodetic` about the surface location at the
    target's height (surface elevation minus target TVD); North and East
    are kept, the TVD is ``target_tvd``.

    Segments: a list of ``{hold: LENGTH}`` and ``{arc: {dls, toolface |
    azimuth, to_inclination | length}}`` or ``{arc: {dls, to_inclination,
    to_azimuth}}``; see :func:`~mwd.planning.design_segments`.

    Raises
    ------
    ValueError
        ``"<source>: <key>: ..."`` for unknown, missing, mistyped or
        non-finite keys, and for plans that cannot be met.
    """
    root = Node(d, source).mapping(PLAN_KEYS, what="a mapping of plan keys")
    kind = root["type"].choice(PLAN_TYPES)
    for key in root.keys():
        if key not in COMMON_KEYS and key not in TYPE_KEYS[kind]:
            owners = [t for t in PLAN_TYPES if key in TYPE_KEYS[t]]
            root[key].fail(f"not used by type {kind} (it belongs to {', '.join(owners)})")
    units = root["units"].text()
    with root["units"].reported():
        check_length_units(units)
    name = root["name"].text(str(source))
    max_inc = root["max_inclination"].number(90.0) * DEG

    surface = None
    skeys = ("surface_lat", "surface_lon", "surface_elevation")
    if any(k in root for k in skeys):
        missing = [k for k in skeys if k not in root]
        if missing:
            root[missing[0]].fail("missing (surface_lat, surface_lon and surface_elevation go together)")
        lat, lon, elev = (root[k].number() for k in skeys)
        try:
            surface = SurfaceLocation.from_degrees(lat, lon, elev * LENGTH_UNIT[units])
        except ValueError as exc:
            root.fail(str(exc).replace("lat_deg", "surface_lat").replace("lon_deg", "surface_lon"))

    with root.reported():
        if kind == "segments":
            return design_segments(_parse_segments(root, units), units, max_inc, name, surface)
        return _target_plan(root, kind, units, max_inc, name, surface)


def _rate(root, key, units, required=True):
    """The radius (plan units) of the rate ``key`` (deg/30 m or deg/100 ft); None when optional and missing."""
    v = root[key].number(positive=True) if required else root[key].number(None, positive=True)
    return None if v is None else radius_from_dls(v, units)


def _target_plan(root: Node, kind, units, max_inc, name, surface):
    if "kop_tvd" in root and "kop_md" in root:
        root["kop_md"].fail("give kop_tvd or kop_md, not both (they are the same above a vertical section)")
    if not ("kop_tvd" in root or "kop_md" in root):
        root["kop_tvd"].fail("missing (give kop_tvd or kop_md)")
    kop = root["kop_tvd" if "kop_tvd" in root else "kop_md"].number(nonnegative=True)
    tvd = root["target_tvd"].number(positive=True)

    to_inclination = kind == "build-hold-drop" and ("hold_inclination" in root or "drop_start_tvd" in root)
    target_keys = [k for k in ("target_north", "target_east", "target_lat", "target_lon", "drop_end_tvd")
                   if k in root]
    if to_inclination:
        if target_keys:
            root[target_keys[0]].fail("not used when the well is designed to hold_inclination and drop_start_tvd "
                                      "(the reach follows from the geometry along azimuth)")
        R1 = _rate(root, "build_rate", units)
        R2 = _rate(root, "drop_rate", units)
        theta = root["hold_inclination"].number(positive=True)
        z_dop = root["drop_start_tvd"].number(positive=True)
        thf = root["final_inclination"].number(nonnegative=True)
        azi = root["azimuth"].number()
        return design_build_hold_drop_to_inclination(kop, azi * DEG, R1, theta * DEG, z_dop, R2, thf * DEG, tvd,
                                                     units, max_inc, name, surface)
    if "azimuth" in root:
        root["azimuth"].fail("only used with hold_inclination and drop_start_tvd; a target fixes the direction")

    has_ne = [k for k in ("target_north", "target_east") if k in root]
    has_ll = [k for k in ("target_lat", "target_lon") if k in root]
    if has_ne and has_ll:
        root[has_ll[0]].fail("give the target as target_north/target_east or as target_lat/target_lon, not both")
    if has_ll:
        lat = root["target_lat"].number()
        lon = root["target_lon"].number()
        if surface is None:
            root["target_lat"].fail("a geodetic target needs surface_lat, surface_lon and surface_elevation")
        if abs(lat) > 90:
            root["target_lat"].fail(f"{lat:g} deg is outside [-90, 90]")
        with root["target_lon"].reported():
            lon = normalize_longitude_deg(lon, "target_lon")
        f = LENGTH_UNIT[units]
        nev = local_from_geodetic(lat * DEG, lon * DEG, surface.h - tvd * f, surface)
        north, east = float(nev[0]) / f, float(nev[1]) / f
    else:
        if not has_ne:
            root["target_north"].fail("missing (give target_north and target_east, or target_lat and target_lon)")
        north = root["target_north"].number()
        east = root["target_east"].number()

    if kind == "build-hold":
        return design_build_hold(kop, tvd, north, east, _rate(root, "build_rate", units), units, max_inc, name,
                                 surface)
    if kind == "deep-build":
        return design_deep_build(kop, tvd, north, east, _rate(root, "build_rate", units, required=False), units,
                                 max_inc, name, surface)
    R1 = _rate(root, "build_rate", units)
    R2 = _rate(root, "drop_rate", units)
    thf = root["final_inclination"].number(nonnegative=True)
    z2 = root["drop_end_tvd"].number(None)
    return design_build_hold_drop(kop, tvd, north, east, R1, R2, thf * DEG, z2, units, max_inc, name, surface)


def load_plan(path) -> PlannedWell:
    """Read a YAML plan file (see :func:`plan_from_dict`); the name defaults to the file's stem.

    Raises ValueError naming the file for a missing or unreadable file
    (not UTF-8, not valid YAML, a key written twice) and for every problem
    :func:`plan_from_dict` finds.
    """
    path = Path(path)
    d = read_yaml(path, "plan")
    if isinstance(d, dict) and "name" not in d:
        d = {**d, "name": path.stem}
    return plan_from_dict(d, source=str(path))
