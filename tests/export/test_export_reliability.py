"""The parameter exports are strict, carry their units and their root pair as such, take
ROS 2 node names with namespaces and wildcards; an export is one transaction and never
replaces a user's files without ``--overwrite``."""

from __future__ import annotations

import errno
import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from export_fixtures import make_table
from helpers import TABLE1
from typer.testing import CliRunner

import linterp.export as E
from linterp.cli import app
from linterp.errors import LinterpError, WriteFailed
from linterp.export import export_controller
from linterp.io.results import write_validation
from linterp.report.robust import validation_rows

runner = CliRunner()


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def li_table(tmp_path_factory):
    return make_table(tmp_path_factory.mktemp("li"), "li", 2, "lsq")


def test_json_is_strict_when_the_row_has_an_infinite_cost(li_table, tmp_path):
    t = pq.read_table(li_table)
    i = t.column_names.index("cost")
    cost = t.column("cost").to_numpy().copy()
    cost[3] = np.inf  # status ok, never reached the trajectory: a real inf cost
    pq.write_table(t.set_column(i, "cost", pa.array(cost)), tmp_path / "t.parquet")
    res = export_controller(tmp_path / "t.parquet", out_dir=tmp_path / "o", sim=3, lang="json")
    data = _strict(res.files[0].read_text())
    assert data["cost"] is None and data["sim"] == 3


def test_every_parameter_with_a_unit_says_it(li_table, tmp_path):
    opts = {"antiwindup": "conditional", "limits": (0.7, 1.7)}
    res = export_controller(li_table, out_dir=tmp_path, lang="json", options=opts)
    data = _strict(res.files[0].read_text())
    assert data["Ts_unit"] == "s" and data["hold_delta_unit"] == "m"
    assert data["K1_unit"] == "s^-1" and data["K2_unit"] == "s^-2"
    assert data["limits_unit"] == "m/s, rad/s" and "k_unit" not in data


def test_a_complex_pair_is_written_as_a_pair(tmp_path):
    args = ["search", "--p", "2", "--complex-pair", "--method", "sobol", "--budget", "4",
            "--config", str(TABLE1), "--set", "simulation.n_steps=20", "--out", str(tmp_path)]  # fmt: skip
    assert runner.invoke(app, args).exit_code == 0
    table = tmp_path / "tune_li_lsq_p2_sobol_pair.parquet"
    out = export_controller(table, out_dir=tmp_path / "o", lang="json")
    data = _strict(out.files[0].read_text())
    assert len(data["roots"]) == 1 and 0 < data["pair_rho"] < 1
    assert 0 < data["pair_phi"] < math.pi and data["pair_phi_unit"] == "rad"


@pytest.mark.parametrize("name", ["/ns/node", "/a/b/tracker", "/**", "/**/tracker", "tracker"])
def test_ros2_node_names_with_namespaces_and_wildcards(li_table, tmp_path, name):
    yaml = pytest.importorskip("yaml")
    res = export_controller(li_table, out_dir=tmp_path, lang="yaml", node_name=name)
    doc = yaml.safe_load(res.files[0].read_text())
    assert list(doc) == [name] and doc[name]["ros__parameters"]["Ts"] == 0.1


@pytest.mark.parametrize("name", ["9x", "/ns//node", "/", "ns/node/", "/**/**", "a b"])
def test_bad_node_names_are_refused(li_table, tmp_path, name):
    with pytest.raises(LinterpError, match="node_name must be"):
        export_controller(li_table, out_dir=tmp_path / "o", lang="yaml", node_name=name)
    assert not (tmp_path / "o").exists()


def test_a_full_disk_leaves_none_of_the_files(li_table, tmp_path, monkeypatch):
    real, calls = E.write_atomic, []

    def fail_third(target, content, mode):
        calls.append(target)
        if len(calls) == 3:
            raise WriteFailed(f"cannot write '{target}': {errno.errorcode[errno.ENOSPC]}")
        return real(target, content, mode)

    monkeypatch.setattr(E, "write_atomic", fail_third)
    with pytest.raises(WriteFailed):
        export_controller(li_table, out_dir=tmp_path / "x")
    assert len(calls) == 3 and not (tmp_path / "x").exists()
    (tmp_path / "y").mkdir()
    (tmp_path / "y" / "mine.txt").write_text("kept\n")
    calls.clear()
    with pytest.raises(WriteFailed):
        export_controller(li_table, out_dir=tmp_path / "y")
    assert [f.name for f in (tmp_path / "y").iterdir()] == ["mine.txt"]


def test_export_refuses_a_directory_with_files_unless_overwrite(li_table, tmp_path):
    d = tmp_path / "proj"
    d.mkdir()
    (d / "README.md").write_text("mine\n")
    (d / "Makefile").write_text("all:\n")
    args = ["export", "--from", str(li_table), "--out", str(d)]
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "--overwrite" in res.stderr
    assert (d / "README.md").read_text() == "mine\n" and (d / "Makefile").read_text() == "all:\n"
    res = runner.invoke(app, [*args, "--overwrite"])
    assert res.exit_code == 0, res.output
    assert (d / "README.md").read_text() != "mine\n" and (d / "golden.csv").is_file()
    assert not [f for f in d.iterdir() if f.name.startswith(".")]  # no staging left


def test_the_validation_summary_is_strict_json_and_reads_back(tmp_path):
    import pandas as pd

    summary = {"label": "x", "median": math.inf, "p95": math.inf, "max": math.inf,
               "mean_finite": 0.5, "n_scenarios": 1}  # fmt: skip
    table = pd.DataFrame({"scenario": [0], "cost_reach": [math.inf], "cost_whole": [math.inf],
                          "iae": [1.0], "diverged_at": [3]})  # fmt: skip
    target = write_validation(summary, table, tmp_path)
    data = _strict(target.read_text())
    assert data["max"] is None and data["mean_finite"] == 0.5
    back = validation_rows(tmp_path)["x"]
    assert back["max"] == math.inf and back["median"] == math.inf


def test_output_limits_are_on_by_default_and_a_flag_removes_them(li_table, tmp_path):
    from linterp.export.spec import plant_limits
    from linterp.io.kinds import read_table

    limits = plant_limits(read_table(li_table).meta["config"])
    args = ["export", "--from", str(li_table), "--lang", "json", "--out"]
    assert runner.invoke(app, [*args, str(tmp_path / "on")]).exit_code == 0
    on = _strict((tmp_path / "on" / "linterp_li.json").read_text())
    assert on["saturate_output"] is True and on["limits"] == list(limits)
    res = runner.invoke(app, [*args, str(tmp_path / "off"), "--no-output-limits"])
    assert res.exit_code == 0
    off = _strict((tmp_path / "off" / "linterp_li.json").read_text())
    assert off["saturate_output"] is False and "limits" not in off
    assert runner.invoke(app, [*args[:3], "--out", str(tmp_path / "c")]).exit_code == 0
    header = (tmp_path / "c" / "linterp_params.h").read_text()
    assert ".saturate_output = 1" in header and f".V_max = LT_C({limits[0]!r})" in header
