"""Tests of mwd.files: the CSV column reader (row numbering, field counts, duplicate names) and the
output folder that is replaced all together or not at all."""

import os

import numpy as np
import pandas as pd
import pytest

from mwd import files, paths


def test_read_csv_columns_matches_names_and_counts_data_rows(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("\ufeff md , INC,Azi,note\n0,0,0,x\n\n10, 5 ,90\n20,\"6\",91,y\n")
    cols = files.read_csv_columns(f, ("MD", "Inc", "Azi"))
    np.testing.assert_array_equal(cols["MD"], [0, 10, 20])
    np.testing.assert_array_equal(cols["Inc"], [0, 5, 6])
    f.write_text("MD,Inc,Azi\n0,0,0\n\n\n10,x,0\n")  # blank lines are not rows: the bad cell is on data row 2
    with pytest.raises(ValueError, match=r"a.csv, row 2, column Inc: 'x' is not a number"):
        files.read_csv_columns(f, ("MD", "Inc", "Azi"))
    f.write_text("MD,Inc,Azi\n0,,nan\n")  # empty and nan cells come back as NaN for the caller to refuse
    cols = files.read_csv_columns(f, ("MD", "Inc", "Azi"))
    assert np.isnan(cols["Inc"][0]) and np.isnan(cols["Azi"][0])


@pytest.mark.parametrize("content, message", [
    ("MD,Inc,Azi\n0,0,0,1\n10,5,0,2\n", r"row 1: 4 fields, but the header names 3 columns"),
    ("MD,Inc,Azi\n0,0,0\n10,5,0,2\n", r"row 2: 4 fields"),
    ("md,Inc,Azi,MD\n0,0,0,1\n", r"columns md and MD both name column MD"),
    ("MD,Inc,Azi,MD\n0,0,0,1\n", r"columns MD and MD both name column MD"),
    ("MD,Inc\n0,0\n", r"missing column Azi \(found: MD, Inc\)"),
    ("", r"not a readable CSV file"),
    ("\n\n", r"not a readable CSV file"),
])
def test_read_csv_columns_refuses(tmp_path, content, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    with pytest.raises(ValueError, match=message):
        files.read_csv_columns(f, ("MD", "Inc", "Azi"))


def test_read_csv_columns_missing_folder_and_binary(tmp_path):
    with pytest.raises(ValueError, match="none.csv: no such file"):
        files.read_csv_columns(tmp_path / "none.csv", ("MD",))
    with pytest.raises(ValueError, match="is a folder, not a file"):
        files.read_csv_columns(tmp_path, ("MD",))
    f = tmp_path / "bin.csv"
    f.write_bytes(b"MD\n\xff\xfe\n")
    with pytest.raises(ValueError, match="bin.csv: not a readable CSV file"):
        files.read_csv_columns(f, ("MD",))


def _listing(path):
    return sorted(p.name for p in path.iterdir())


def test_output_folder_new_and_replaced(tmp_path):
    out = tmp_path / "a" / "run"
    with files.OutputFolder(out, "--out") as o:
        o.write_csv("x.csv", pd.DataFrame({"v": [1.0]}))
        (o.staging / "fig.png").write_bytes(b"png")
        assert not out.exists()  # nothing visible before commit
        written = o.commit()
    assert written == [str(out / "x.csv"), str(out / "fig.png")]
    assert _listing(out) == ["fig.png", "x.csv"] and _listing(out.parent) == ["run"]
    (out / "mine.txt").write_text("user file")
    with files.OutputFolder(out, "--out") as o:
        o.write_csv("x.csv", pd.DataFrame({"v": [2.0]}))
        o.commit()
    assert _listing(out) == ["fig.png", "mine.txt", "x.csv"]  # other files are left alone
    assert pd.read_csv(out / "x.csv").v[0] == 2.0


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_output_folder_failure_while_writing_leaves_old_outputs(tmp_path, monkeypatch, error):
    out = tmp_path / "run"
    out.mkdir()
    (out / "x.csv").write_text("old x\n")
    (out / "y.csv").write_text("old y\n")
    calls = []

    def failing(real):  # the second file written fails, whichever writer (pandas or files.csv_text) writes it
        def write(*a, **k):
            calls.append(1)
            if len(calls) == 2:
                raise error
            return real(*a, **k)
        return write

    monkeypatch.setattr(pd.DataFrame, "to_csv", failing(pd.DataFrame.to_csv))
    monkeypatch.setattr(files, "csv_text", failing(files.csv_text))
    with pytest.raises((ValueError, KeyboardInterrupt)) as info:
        with files.OutputFolder(out, "--out") as o:
            o.write_csv("x.csv", pd.DataFrame({"v": [1.0]}))
            o.write_csv("y.csv", pd.DataFrame({"v": [1.0]}))
            o.commit()
    if isinstance(error, OSError):
        assert "--out" in str(info.value) and "No space left" in str(info.value)
    assert _listing(out) == ["x.csv", "y.csv"]  # no temporary file or folder left behind
    assert (out / "x.csv").read_text() == "old x\n" and (out / "y.csv").read_text() == "old y\n"
    assert _listing(tmp_path) == ["run"]


def test_output_folder_failure_while_replacing_rolls_back(tmp_path, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    for n in ("x.csv", "errors.png"):
        (out / n).write_text(f"old {n}")
    real = os.replace

    def failing(src, dst):
        if str(dst).endswith("errors.png") and "tmp" in str(src) and ".old" not in str(src) + str(dst):
            raise PermissionError(13, "Permission denied")
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", failing)
    with pytest.raises(ValueError, match="cannot replace the old outputs; they are left as they were"):
        with files.OutputFolder(out, "--out") as o:
            o.write_csv("x.csv", pd.DataFrame({"v": [1.0]}))
            (o.staging / "errors.png").write_text("new")
            o.add("errors.png")
            o.commit()
    assert _listing(out) == ["errors.png", "x.csv"]
    assert (out / "x.csv").read_text() == "old x.csv" and (out / "errors.png").read_text() == "old errors.png"


def test_output_folder_refuses_a_file_and_a_read_only_folder(tmp_path, monkeypatch):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(ValueError, match="--out: .*file: is a file, not a folder"):
        files.OutputFolder(f, "--out").__enter__()
    with pytest.raises(ValueError, match="file is a file, not a folder"):
        files.OutputFolder(f / "sub", "--out").__enter__()
    monkeypatch.setattr(files.os, "access", lambda p, mode: False)
    with pytest.raises(ValueError, match="--out: .*cannot write in .* \\(read-only\\)"):
        files.OutputFolder(tmp_path / "new", "--out").__enter__()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs file permissions (not root)")
def test_output_folder_refuses_a_real_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="read-only"):
            files.OutputFolder(ro / "run", "--out").__enter__()
    finally:
        ro.chmod(0o700)


def test_first_non_finite():
    df = pd.DataFrame({"a": [1.0, 2.0], "name": ["x", "y"], "b": [0.0, np.inf]})
    assert files.first_non_finite(df) == (2, "b")
    assert files.first_non_finite(df.iloc[:1]) is None


def test_comment_lines_and_fields_read_a_cached_tables_provenance(tmp_path):
    from mwd import files

    path = tmp_path / "table.csv"
    path.write_text("# made by: tools/x.py\n#no space: kept\n# free text\na,b\n1,2\n# not a header\n",
                    encoding="utf-8")
    assert files.comment_lines(path) == ["made by: tools/x.py", "no space: kept", "free text"]
    assert files.comment_fields(path) == {"made by": "tools/x.py", "no space": "kept"}
    with pytest.raises(ValueError, match=r"missing\.csv: cannot read .*; run tools/x\.py"):
        files.comment_lines(tmp_path / "missing.csv", "run tools/x.py")


def test_check_made_by_refuses_another_version_or_a_changed_scenario(tmp_path):
    import mwd

    path = tmp_path / "results.csv"
    meta = {"package_version": mwd.__version__, "scenario_hash a": "h1", "scenario_hash b": "h2"}
    jobs = {"scenario_hash a": ("'a' (case1)", "h1"), "scenario_hash b": ("'b' (case3)", "h2")}
    files.check_made_by(path, meta, "run tools/x.py", jobs)  # all current: nothing raised
    with pytest.raises(ValueError, match=rf"results.csv: made by package version '0.0.1', this is "
                                         rf"'{mwd.__version__}'; run tools/x.py"):
        files.check_made_by(path, {**meta, "package_version": "0.0.1"}, "run tools/x.py", jobs)
    with pytest.raises(ValueError, match=r"results.csv: the scenario of 'b' \(case3\) has changed since the file "
                                         r"was made; run tools/x.py"):
        files.check_made_by(path, meta, "run tools/x.py", {**jobs, "scenario_hash b": ("'b' (case3)", "h3")})
    with pytest.raises(ValueError, match="made by package version None"):
        files.check_made_by(path, {"package version": mwd.__version__}, "run tools/x.py", {})


@pytest.mark.parametrize("module, reader, name", [
    ("interference", "read_filter_results", "path"), ("shocks", "read_results", "path"),
    ("heading", "read_results", "folder"), ("ablation", "read_results", "folder")])
def test_cached_results_readers_refuse_a_file_of_another_version(module, reader, name, tmp_path):
    """Each reader of a cached results file checks its provenance (files.check_made_by) before reading."""
    import importlib
    import shutil

    mod = importlib.import_module(f"mwd.{module}")
    read = getattr(mod, reader)
    src = {"interference": lambda: mod._filter_results_path(), "shocks": lambda: mod._results_path(),
           "heading": lambda: mod._results_dir() / mod.RESULTS_FILE,
           "ablation": lambda: paths.DATA_DIR / "results" / mod.TABLE_FILE}[module]()
    folder = tmp_path / "results"
    shutil.copytree(src.parent, folder)
    copy = folder / src.name
    text = copy.read_text(encoding="utf-8")
    key = "package version: " if module == "ablation" else "package_version: "
    assert key in text
    copy.write_text(text.replace(key, key + "0.0.0+old", 1), encoding="utf-8")  # e.g. "0.0.0+old0.5.0"
    with pytest.raises(ValueError, match=r"made by package version '0\.0\.0\+old"):
        read(**{name: copy if name == "path" else folder})
