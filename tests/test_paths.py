"""Tests of mwd.paths: data files are found from the package, not the working directory."""

import os
from pathlib import Path

import pytest

import mwd


def test_data_path_independent_of_cwd(tmp_path):
    here = os.getcwd()
    try:
        os.chdir(tmp_path)
        p = mwd.data_path("bourgoyne_build_3deg_per_100ft.csv")
    finally:
        os.chdir(here)
    assert p.is_file() and p.parent.name == "data"


def test_missing_data_file():
    with pytest.raises(ValueError, match="data file: 'nope.csv' not found"):
        mwd.data_path("nope.csv")


def test_data_dir_of_an_installed_wheel_is_inside_the_package(tmp_path, monkeypatch):
    from mwd import paths

    pkg = tmp_path / "site-packages" / "mwd"
    (pkg / "data").mkdir(parents=True)
    monkeypatch.setattr(paths, "_PACKAGE", pkg)
    assert paths._data_dir() == pkg / "data"
    (pkg / "data").rmdir()
    assert paths._data_dir() == tmp_path / "site-packages" / "data"  # a checkout: data/ beside the package


def test_resolve_bare_names_in_the_data_folder(tmp_path, monkeypatch):
    from mwd.paths import DATA_DIR, resolve

    monkeypatch.chdir(tmp_path)
    assert resolve("case1", "scenarios") == DATA_DIR / "scenarios" / "case1.yaml"
    assert resolve("case1.yaml", "scenarios") == DATA_DIR / "scenarios" / "case1.yaml"
    assert resolve("stim300", "presets") == DATA_DIR / "presets" / "stim300.yaml"
    assert resolve("thesis_table_5_4") == DATA_DIR / "thesis_table_5_4.yaml"
    assert resolve("bourgoyne_build_3deg_per_100ft", suffix=".csv") == DATA_DIR / "bourgoyne_build_3deg_per_100ft.csv"


def test_resolve_prefers_the_working_directory_and_reports_misses_unchanged(tmp_path, monkeypatch):
    from mwd.paths import resolve

    monkeypatch.chdir(tmp_path)
    (tmp_path / "thesis_table_5_4.yaml").write_text("name: mine\n")
    assert resolve("thesis_table_5_4.yaml") == Path("thesis_table_5_4.yaml")
    assert resolve("nope", "scenarios") == Path("nope")
    assert resolve("sub/case1", "scenarios") == Path("sub/case1")  # a path with a folder is not a bare name
    assert resolve(tmp_path / "absent.yaml") == tmp_path / "absent.yaml"
    (tmp_path / "scenarios").mkdir()
    assert resolve("scenarios") == Path("scenarios")  # an existing folder is the caller's to refuse


def test_cli_plan_by_bare_name(tmp_path, monkeypatch, capsys):
    from mwd import cli, plan_file
    from mwd.paths import DATA_DIR

    monkeypatch.chdir(tmp_path)
    assert cli.main(["plan", "thesis_table_5_4"]) == 0
    expected = plan_file.load_plan(DATA_DIR / "thesis_table_5_4.yaml").listing(None)
    assert capsys.readouterr().out == expected.to_csv(index=False, float_format="%.4f", lineterminator="\n")
