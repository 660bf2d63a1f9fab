"""Tests of mwd.config, the one reader of the YAML files, and of mwd.quantities.

Outside references: YAML 1.1 as PyYAML's safe loader reads it (2018-02-30
matches the timestamp pattern and would be a date; ``yes``/``no`` are
booleans); the SI definitions of the units (1 deg/h = pi / 648000 rad/s,
1 mg = 9.80665e-3 m/s^2, 1 ppm = 1e-6).
"""

import math

import pytest

from mwd import quantities, sensors
from mwd.config import Node, parse_yaml, read_yaml


def test_dates_stay_text_and_other_scalars_keep_their_yaml_types():
    d = parse_yaml("date: 2018-02-30\nok: 2018-01-01\nn: 3\nx: 1.5\nb: yes\ns: 'false'\n")
    assert d == {"date": "2018-02-30", "ok": "2018-01-01", "n": 3, "x": 1.5, "b": True, "s": "false"}


@pytest.mark.parametrize("text, message", [
    ("build_rate: 3\nunits: m\nbuild_rate: 4\n", r"f\.yaml: build_rate: duplicated key \(lines 1 and 3\)"),
    ("aiding:\n  outages_s:\n    - {a: 1, a: 2}\n", r"f\.yaml: aiding\.outages_s\[1\]\.a: duplicated key"),
    ("a: [1, 2\n", r"f\.yaml: not valid YAML"),
])
def test_parse_errors_name_the_file_and_key(text, message):
    with pytest.raises(ValueError, match=message):
        parse_yaml(text, "f.yaml")


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.yaml: no such plan file"):
        read_yaml(tmp_path / "nope.yaml", "plan")
    with pytest.raises(ValueError, match=r": is a folder, not a plan file"):
        read_yaml(tmp_path, "plan")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: Caf\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1\.yaml: not UTF-8 text \(byte 0xe9 at offset 9\)"):
        read_yaml(bad, "preset")
    assert read_yaml(_write(tmp_path / "empty.yaml", "")) is None


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


N = Node({"x": 2.5, "i": 3, "f": 3.0, "b": True, "t": "false", "s": "1e3", "nan": float("nan"), "neg": -1,
          "v": [1, 2], "sec": {"k": 1}, "none": None}, "f.yaml")


@pytest.mark.parametrize("call, message", [
    (lambda: N["b"].number(), r"f\.yaml: b: expected a number, got True \(boolean\)"),
    (lambda: N["s"].number(), r"f\.yaml: s: expected a number, got '1e3' \(text\) \(YAML reads numbers such as 1e3"),
    (lambda: N["nan"].number(), r"f\.yaml: nan: must be a finite number, got nan"),
    (lambda: N["neg"].number(positive=True), r"neg: must be positive, got -1"),
    (lambda: N["neg"].number(nonnegative=True), r"neg: must not be negative, got -1"),
    (lambda: N["missing"].number(), r"f\.yaml: missing: missing \(required\)"),
    (lambda: N["none"].number(), r"f\.yaml: none: missing \(required\)"),
    (lambda: N["x"].integer(), r"x: expected a whole number, got 2\.5"),
    (lambda: N["b"].integer(), r"b: expected a whole number, got True"),
    (lambda: N["i"].integer(minimum=4), r"i: must be at least 4, got 3"),
    (lambda: N["t"].boolean(), r"t: expected true or false, got 'false' \(text\)"),
    (lambda: N["i"].text(), r"i: expected text, got 3 \(int\)"),
    (lambda: N["t"].choice(("a", "b")), r"t: 'false' must be one of a, b"),
    (lambda: N["v"].numbers(3), r"v: expected 3 numbers, got 2: \[1, 2\]"),
    (lambda: N["x"].numbers(2, what="[start, end]"), r"x: expected a list of 2 numbers \[start, end\], got 2\.5"),
    (lambda: N["x"].items("a list of shocks"), r"x: expected a list of shocks, got 2\.5 \(float\)"),
    (lambda: N["x"].mapping(), r"x: expected a mapping of keys, got 2\.5"),
    (lambda: N["sec"].mapping(("j",)), r"f\.yaml: sec\.k: unknown key \(known: j\)"),
    (lambda: Node({"v": [[1, "a"]]}, "f.yaml")["v"].items()[0].numbers(2), r"f\.yaml: v\[1\]\[2\]: expected a number"),
])
def test_typed_readers_refuse_what_they_do_not_read(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_typed_readers_and_defaults():
    assert N["x"].number() == 2.5 and N["i"].number() == 3.0 and isinstance(N["i"].number(), float)
    assert N["f"].integer() == 3 and isinstance(N["f"].integer(), int)
    assert N["b"].boolean() is True and N["missing"].boolean(False) is False
    assert N["none"].number(7.0) == 7.0 and N["missing"].choice(("a",), None) is None
    assert N["v"].numbers(2) == (1.0, 2.0)
    assert N["missing"].items() == [] and N["missing"].mapping().keys() == []
    assert [n.path for n in Node({"l": [1, 2]}, "f")["l"].items()] == ["l[1]", "l[2]"]  # counted from 1
    assert N["sec"]["k"].path == "sec.k" and "k" in N["sec"] and "none" not in N


def test_reported_prefixes_lower_errors_once():
    node = Node({"date": "x"}, "f.yaml")["date"]
    for raised, expected in (("date: bad", "f.yaml: date: bad"), ("other: bad", "f.yaml: date: other: bad"),
                             ("f.yaml: already named", "f.yaml: already named")):
        with pytest.raises(ValueError) as exc:
            with node.reported():
                raise ValueError(raised)
        assert str(exc.value) == expected


# --------------------------------------------------------------------------
# datasheet quantities
# --------------------------------------------------------------------------

@pytest.mark.parametrize("text, kind, si", [
    ("4 deg/h", "angular rate", 4 * math.pi / 648000),
    ("0.75 mg", "acceleration", 0.75 * 9.80665e-3),
    ("300 ppm", "ratio", 300e-6),
    ("0.15 °/sqrt(h)", "angle random walk", 0.15 * math.pi / 180 / 60),
    ("60 µg/sqrt(Hz)", "velocity random walk", 60e-6 * 9.80665),
    ("1 mrad", "angle", 1e-3),
    ("5 deg/h/g", "angular rate per acceleration", 5 * math.pi / 648000 / 9.80665),
])
def test_quantities_to_si(text, kind, si):
    assert quantities.parse_quantity(text, "w", kind) == pytest.approx(si, rel=1e-15)
    assert quantities.parse_quantity(text, "w") == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize("text, kind, message", [
    ("4 ppm", "angular rate", r"w: '4 ppm' is in a unit of ratio; this key takes angular rate \(e\.g\. rad/s"),
    ("1 deg/h", "acceleration", r"w: '1 deg/h' is in a unit of angular rate; this key takes acceleration"),
    ("4", "angular rate", r"w: '4' needs a number and a unit"),
    (4, "angular rate", r"w: 4 needs a unit"),
    ("4 furlongs", None, r"w: unknown unit 'furlongs'"),
    ("1e999 deg/h", None, r"w: '1e999 deg/h' is not finite"),
])
def test_quantities_refuse_wrong_units(text, kind, message):
    with pytest.raises(ValueError, match=message):
        quantities.parse_quantity(text, "w", kind)


def test_every_preset_key_has_a_unit_kind():
    for section, keys in sensors.PRESET_KEYS.items():
        for key, kind in keys.items():
            assert kind in quantities.UNITS, (section, key)


def test_preset_file_errors_name_the_file_and_key(tmp_path):
    p = _write(tmp_path / "p.yaml", "gyro:\n  bias: 4 ppm\n")
    with pytest.raises(ValueError, match=r"p\.yaml: gyro\.bias: '4 ppm' is in a unit of ratio"):
        sensors.load_preset(p)
    p = _write(tmp_path / "p.yaml", "accel:\n  bias: 1 deg/h\n")
    with pytest.raises(ValueError, match=r"p\.yaml: accel\.bias: '1 deg/h' is in a unit of angular rate"):
        sensors.load_preset(p)
    p = _write(tmp_path / "p.yaml", "gyro:\n  bias: 4 deg/h\n  bias: 5 deg/h\n")
    with pytest.raises(ValueError, match=r"p\.yaml: gyro\.bias: duplicated key \(lines 2 and 3\)"):
        sensors.load_preset(p)
    with pytest.raises(ValueError, match=r"preset: 'nope' not found \(presets: adxrs150_adxl105, navigation"):
        sensors.load_preset("nope")
