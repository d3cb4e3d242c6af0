"""``linterp export``: real runs, the --check round trip and one-line errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from export_fixtures import make_table, needs_cc
from helpers import ROOT
from typer.testing import CliRunner

from linterp.cli import app
from linterp.export.spec import load_spec

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return make_table(tmp_path_factory.mktemp("t"), "li", 1, "arc")


@needs_cc
def test_export_c_with_check(table, tmp_path):
    res = run("export", "--from", table, "--out", tmp_path, "--precision", "float", "--check")
    assert res.exit_code == 0, res.output
    best = load_spec(table)
    assert f"export li sim {best.sim} of" in res.stdout and "(float)" in res.stdout
    assert "PASS" in res.stdout and "wrote" in res.stdout
    assert (tmp_path / "linterp_li.c").exists() and (tmp_path / "golden.csv").exists()


def test_export_json_sim(table, tmp_path):
    res = run("export", "--from", table, "--out", tmp_path, "--lang", "json", "--sim", 2)
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "linterp_li.json").read_text())
    assert data["sim"] == 2 and data["v_law"] == "arc" and data["p"] == 1


def test_export_antiwindup_options_reach_the_code(table, tmp_path):
    res = run("export", "--from", table, "--out", tmp_path, "--antiwindup", "conditional",
              "--limits", "0.75,1.745", "--gate", "0.2", "--saturate-output")  # fmt: skip
    assert res.exit_code == 0, res.output
    code = (tmp_path / "linterp_params.h").read_text()
    assert ".V_max = LT_C(0.75)" in code and ".gate = LT_C(0.2)" in code
    assert ".saturate_output = 1" in code and ".antiwindup = LI_AW_CONDITIONAL" in code
    assert "anti-windup conditional" in res.stdout


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--lang", "c++"], "lang must be one of c, json, toml, yaml; got 'c++'"),
        (["--sim", "3", "--best"], "give either --sim N or --best, not both"),
        (["--sim", "40"], "sim must be one of the table's sims, 0..5; got 40"),
        (["--limits", "1"], "--limits must be V_max,W_max"),
        (["--antiwindup", "clamp"], "clamp must be a finite number > 0"),
        (["--lang", "json", "--check"], "--check needs --lang c"),
    ],
)
def test_bad_input_exits_2_with_one_line(table, tmp_path, args, fragment):
    res = run("export", "--from", table, "--out", tmp_path / "o", *args)
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.startswith("error: ") and "\n" not in err and fragment in err, err
    assert not (tmp_path / "o").exists()


def test_missing_table_and_out_is_a_file(tmp_path, table):
    res = run("export", "--from", tmp_path / "none.parquet", "--out", tmp_path)
    assert res.exit_code == 2 and "does not exist" in res.stderr
    f = tmp_path / "file"
    f.write_text("x")
    res = run("export", "--from", table, "--out", f, "--lang", "toml")
    assert res.exit_code == 2 and "exists and is not a directory" in res.stderr


def test_console_entry_lists_export():
    out = subprocess.run(
        [sys.executable, "-m", "linterp", "--help"], capture_output=True, text=True, cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    assert out.returncode == 0 and "export" in out.stdout
